"""The numbers of DCP 1.0 (Distributed Co-Simulation Protocol Specification 1.0, Modelica
Association, 2019): PDU type ids, slave states, error codes, data types, operating modes, scopes,
transport protocols and log levels, as they go on the wire (one byte, two for error codes)."""

from __future__ import annotations

from enum import IntEnum


class PduType(IntEnum):
    STC_register = 0x01
    STC_deregister = 0x02
    STC_prepare = 0x03
    STC_configure = 0x04
    STC_initialize = 0x05
    STC_run = 0x06
    STC_do_step = 0x07
    STC_send_outputs = 0x08
    STC_stop = 0x09
    STC_reset = 0x0A
    CFG_time_res = 0x20
    CFG_steps = 0x21
    CFG_input = 0x22
    CFG_output = 0x23
    CFG_clear = 0x24
    CFG_target_network_information = 0x25
    CFG_source_network_information = 0x26
    CFG_parameter = 0x27
    CFG_tunable_parameter = 0x28
    CFG_param_network_information = 0x29
    CFG_logging = 0x2A
    CFG_scope = 0x2B
    INF_state = 0x80
    INF_error = 0x81
    INF_log = 0x82
    RSP_ack = 0xB0
    RSP_nack = 0xB1
    RSP_state_ack = 0xB2
    RSP_error_ack = 0xB3
    RSP_log_ack = 0xB4
    NTF_state_changed = 0xE0
    NTF_log = 0xE1
    DAT_input_output = 0xF0
    DAT_parameter = 0xF1


class State(IntEnum):
    ALIVE = 0x00
    CONFIGURATION = 0x01
    PREPARING = 0x02
    PREPARED = 0x03
    CONFIGURING = 0x04
    CONFIGURED = 0x05
    INITIALIZING = 0x06
    INITIALIZED = 0x07
    SENDING_I = 0x08
    SYNCHRONIZING = 0x09
    SYNCHRONIZED = 0x0A
    RUNNING = 0x0B
    COMPUTING = 0x0C
    COMPUTED = 0x0D
    SENDING_D = 0x0E
    STOPPING = 0x0F
    STOPPED = 0x10
    ERROR_HANDLING = 0x11
    ERROR_RESOLVED = 0x12


class Error(IntEnum):
    NONE = 0x0000
    PROTOCOL_ERROR_GENERIC = 0x1001
    PROTOCOL_ERROR_HEARTBEAT_MISSED = 0x1002
    PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE = 0x1003
    PROTOCOL_ERROR_PROPERTY_VIOLATED = 0x1004
    PROTOCOL_ERROR_STATE_TRANSITION_IN_PROGRESS = 0x1005
    INVALID_LENGTH = 0x2001
    INVALID_LOG_CATEGORY = 0x2002
    INVALID_LOG_LEVEL = 0x2003
    INVALID_LOG_MODE = 0x2004
    INVALID_MAJOR_VERSION = 0x2005
    INVALID_MINOR_VERSION = 0x2006
    INVALID_NETWORK_INFORMATION = 0x2007
    INVALID_OP_MODE = 0x2008
    INVALID_PAYLOAD = 0x2009
    INVALID_SCOPE = 0x200A
    INVALID_SOURCE_DATA_TYPE = 0x200B
    INVALID_START_TIME = 0x200C
    INVALID_STATE_ID = 0x200D
    INVALID_STEPS = 0x200E
    INVALID_TIME_RESOLUTION = 0x200F
    INVALID_TRANSPORT_PROTOCOL = 0x2010
    INVALID_UUID = 0x2011
    INVALID_VALUE_REFERENCE = 0x2012
    INVALID_SEQUENCE_ID = 0x2013
    INCOMPLETE_CONFIG_GAP_INPUT_POS = 0x3001
    INCOMPLETE_CONFIG_GAP_OUTPUT_POS = 0x3002
    INCOMPLETE_CONFIG_GAP_TUNABLE_POS = 0x3003
    INCOMPLETE_CONFIG_NW_INFO_INPUT = 0x3004
    INCOMPLETE_CONFIG_NW_INFO_OUTPUT = 0x3005
    INCOMPLETE_CONFIG_NW_INFO_TUNABLE = 0x3006
    INCOMPLETE_CONFIG_SCOPE = 0x3007
    INCOMPLETE_CONFIG_STEPS = 0x3008
    INCOMPLETE_CONFIG_TIME_RESOLUTION = 0x3009
    INCOMPLETE_CONFIGURATION = 0x300A
    NOT_SUPPORTED_LOG_ON_NOTIFICATION = 0x4001
    NOT_SUPPORTED_LOG_ON_REQUEST = 0x4002
    NOT_SUPPORTED_VARIABLE_STEPS = 0x4003
    NOT_SUPPORTED_TRANSPORT_PROTOCOL = 0x4004
    NOT_SUPPORTED_PDU = 0x4005
    NOT_SUPPORTED_PDU_SIZE = 0x4006


class DataType(IntEnum):
    uint8 = 0
    uint16 = 1
    uint32 = 2
    uint64 = 3
    int8 = 4
    int16 = 5
    int32 = 6
    int64 = 7
    float32 = 8
    float64 = 9
    string = 10
    binary = 11


class OpMode(IntEnum):
    HRT = 0  # hard real time
    SRT = 1  # soft real time
    NRT = 2  # non-real time: the master steps the slave with STC_do_step


class Scope(IntEnum):
    Initialization_Run_NonRealTime = 0x00
    Initialization = 0x01
    Run_NonRealTime = 0x02


class TransportProtocol(IntEnum):
    UDP_IPv4 = 0
    rfcomm_Bluetooth = 1
    CAN_BASED = 2
    USB = 3
    TCP_IPv4 = 4


class LogLevel(IntEnum):
    FATAL = 0
    ERROR = 1
    WARNING = 2
    INFORMATION = 3
    DEBUG = 4


class LogMode(IntEnum):
    NO_LOGGING = 0
    LOG_ON_REQUEST = 1
    LOG_ON_NOTIFICATION = 2


# struct formats of the fixed-size data types (little endian, as every DCP number on the wire)
FORMAT = {
    DataType.uint8: "B",
    DataType.uint16: "H",
    DataType.uint32: "I",
    DataType.uint64: "Q",
    DataType.int8: "b",
    DataType.int16: "h",
    DataType.int32: "i",
    DataType.int64: "q",
    DataType.float32: "f",
    DataType.float64: "d",
}
