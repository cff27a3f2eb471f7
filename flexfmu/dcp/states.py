"""The DCP 1.0 slave state machine: which PDUs of the master a slave takes in each state, and the
state each state-transition PDU leads to.

The super-states, as the specification groups them:
- ALIVE: not registered; only STC_register (and INF_state) are taken;
- Configuration (CONFIGURATION): CFG_* PDUs set up data, steps, time resolution and network;
- PREPARING/PREPARED, CONFIGURING/CONFIGURED: the configuration is checked and applied;
- Initialization (INITIALIZING, INITIALIZED, SENDING_I): the initialization loop, driven by
  STC_initialize and STC_send_outputs from CONFIGURED;
- Run (SYNCHRONIZING, SYNCHRONIZED, RUNNING, and in NRT COMPUTING, COMPUTED, SENDING_D): entered by
  STC_run; in NRT each STC_do_step computes and STC_send_outputs sends;
- STOPPING/STOPPED: after STC_stop, which every state from PREPARED on takes;
- ERROR_HANDLING/ERROR_RESOLVED: after an error the slave detects itself (a missed heartbeat, a model
  that fails); STC_reset or STC_deregister leave ERROR_RESOLVED. A flexfmu slave answers INF_error
  and INF_log there too, so that a master can ask what went wrong.
"""

from __future__ import annotations

from .constants import PduType, State

S, P = State, PduType
_CONFIGURATION_PDUS = {
    P.CFG_time_res,
    P.CFG_steps,
    P.CFG_input,
    P.CFG_output,
    P.CFG_clear,
    P.CFG_target_network_information,
    P.CFG_source_network_information,
    P.CFG_parameter,
    P.CFG_tunable_parameter,
    P.CFG_param_network_information,
    P.CFG_logging,
    P.CFG_scope,
}
_DATA = {P.DAT_input_output, P.DAT_parameter}
_ALWAYS = {P.INF_state, P.INF_log}

ALLOWED: dict[State, frozenset[PduType]] = {
    state: frozenset(pdus | ({P.INF_state} if state == S.ALIVE else _ALWAYS))
    for state, pdus in {
        S.ALIVE: {P.STC_register},
        S.CONFIGURATION: {P.STC_deregister, P.STC_prepare, *_CONFIGURATION_PDUS},
        S.PREPARING: {P.STC_stop},
        S.PREPARED: {P.STC_configure, P.STC_stop},
        S.CONFIGURING: {P.STC_stop},
        S.CONFIGURED: {P.STC_initialize, P.STC_run, P.STC_stop, *_DATA},
        S.INITIALIZING: {P.STC_stop, *_DATA},
        S.INITIALIZED: {P.STC_send_outputs, P.STC_stop, *_DATA},
        S.SENDING_I: {P.STC_stop, *_DATA},
        S.SYNCHRONIZING: {P.STC_do_step, P.STC_stop, *_DATA},
        S.SYNCHRONIZED: {P.STC_run, P.STC_do_step, P.STC_stop, *_DATA},
        S.RUNNING: {P.STC_do_step, P.STC_stop, *_DATA},
        S.COMPUTING: {P.STC_stop, *_DATA},
        S.COMPUTED: {P.STC_send_outputs, P.STC_stop, *_DATA},
        S.SENDING_D: {P.STC_stop, *_DATA},
        S.STOPPING: {*_DATA},
        S.STOPPED: {P.STC_deregister, P.STC_reset, *_DATA},
        S.ERROR_HANDLING: {P.INF_error, *_DATA},
        S.ERROR_RESOLVED: {P.STC_reset, P.STC_deregister, P.INF_error},
    }.items()
}

# the PDUs that carry the state the master believes the slave is in (state_id)
CARRY_STATE = frozenset(
    {
        P.STC_register,
        P.STC_deregister,
        P.STC_prepare,
        P.STC_configure,
        P.STC_initialize,
        P.STC_run,
        P.STC_do_step,
        P.STC_send_outputs,
        P.STC_stop,
        P.STC_reset,
    }
)


def allowed(state: State, pdu: PduType) -> bool:
    return pdu in ALLOWED[state]
