// A DCP 1.0 master of our own, built against DCPLib (its DcpManagerMaster, UdpDriver and slave
// description reader), for tests/test_dcplib.py: it drives one slave described by a .dcpx through
// the whole state machine, one input and one output (both Float64), and prints what it receives.
//
//   dcp_master DCPX NRT|SRT INPUT_VR OUTPUT_VR STEPS MASTER_PORT
//
// The input at step k is u_k = 0.01 k^2 - 0.5 k. NRT: per step, DAT_input_output(u_k), STC_do_step(1),
// STC_send_outputs, and "k y" printed once the step's outputs arrived. SRT: the slave runs on its own
// clock for STEPS of its time resolution while the master sends u_k at each output it receives;
// every output is printed as "k y". Exit 0 after STC_deregister reached ALIVE; 3 on a timeout, 4 on a
// refused request (the state and error on stderr).
#include <chrono>
#include <iostream>  // before DCPLib, whose LogHelper.hpp uses std::cout without including it
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <thread>

#include <dcp/driver/ethernet/udp/UdpDriver.hpp>
#include <dcp/helper/Helper.hpp>
#include <dcp/logic/DcpManagerMaster.hpp>
#include <dcp/xml/DcpSlaveDescriptionReader.hpp>

static std::mutex lock;
static std::condition_variable changed;
static DcpState state = DcpState::ALIVE;
static int acks = 0, outputs = 0;
static double last_output = 0.0;

static void fail(int code, const char *what) {
    std::fprintf(stderr, "dcp_master: %s (slave state %d)\n", what, (int)state);
    std::fflush(stdout);
    std::_Exit(code);
}

template <typename Done> static void wait_for(Done done, const char *what) {
    std::unique_lock<std::mutex> held(lock);
    if (!changed.wait_for(held, std::chrono::seconds(3), done)) fail(3, what);
}

static void wait_state(DcpState wanted, const char *what) {
    wait_for([wanted] { return state == wanted; }, what);
}

static double input_at(uint64_t k) { return 0.01 * (double)k * (double)k - 0.5 * (double)k; }

int main(int argc, char **argv) {
    if (argc != 7) {
        std::fprintf(stderr, "usage: dcp_master DCPX NRT|SRT INPUT_VR OUTPUT_VR STEPS MASTER_PORT\n");
        return 2;
    }
    std::shared_ptr<SlaveDescription_t> sd = readSlaveDescription(argv[1]);
    const bool nrt = std::strcmp(argv[2], "NRT") == 0;
    const uint64_t in_vr = std::strtoull(argv[3], nullptr, 10), out_vr = std::strtoull(argv[4], nullptr, 10);
    const uint64_t steps = std::strtoull(argv[5], nullptr, 10);
    const uint16_t my_port = (uint16_t)std::atoi(argv[6]);
    const std::string host = *sd->TransportProtocols.UDP_IPv4->Control->host;
    const uint16_t port = *sd->TransportProtocols.UDP_IPv4->Control->port;
    const uint32_t ip = asio::ip::address_v4::from_string(host).to_ulong();
    const uint32_t my_ip = asio::ip::address_v4::from_string("127.0.0.1").to_ulong();

    UdpDriver driver("127.0.0.1", my_port);
    DcpManagerMaster manager(driver.getDcpDriver());
    uint8_t net[6];
    std::memcpy(net, &port, 2);
    std::memcpy(net + 2, &ip, 4);
    driver.getDcpDriver().setSlaveNetworkInformation(1, net);
    driver.getDcpDriver().setTargetNetworkInformation(1, net);  // where this master's inputs go

    manager.setAckReceivedListener<SYNC>([](uint8_t, uint16_t) {
        std::lock_guard<std::mutex> held(lock);
        acks++;
        changed.notify_all();
    });
    manager.setNAckReceivedListener<SYNC>([](uint8_t, uint16_t seq, DcpError error) {
        std::fprintf(stderr, "dcp_master: RSP_nack to %u, error 0x%04x\n", seq, (unsigned)error);
        fail(4, "a request was refused");
    });
    manager.setStateChangedNotificationReceivedListener<SYNC>([](uint8_t, DcpState now) {
        std::lock_guard<std::mutex> held(lock);
        state = now;
        changed.notify_all();
    });
    manager.setDataReceivedListener<SYNC>([](uint16_t dataId, size_t length, uint8_t *payload) {
        if (dataId != 2 || length != 8) return;
        std::lock_guard<std::mutex> held(lock);
        std::memcpy(&last_output, payload, 8);
        outputs++;
        changed.notify_all();
    });
    std::thread receiving(&DcpManagerMaster::start, &manager);
    receiving.detach();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));

    manager.STC_register(1, DcpState::ALIVE, convertToUUID(sd->uuid), nrt ? DcpOpMode::NRT : DcpOpMode::SRT, 1, 0);
    wait_state(DcpState::CONFIGURATION, "no CONFIGURATION after STC_register");
    const Resolution_t &res = sd->TimeRes.resolutions.front();
    manager.CFG_time_res(1, res.numerator, res.denominator);
    manager.CFG_scope(1, 1, DcpScope::Initialization_Run_NonRealTime);
    manager.CFG_scope(1, 2, DcpScope::Initialization_Run_NonRealTime);
    manager.CFG_input(1, 1, 0, in_vr, DcpDataType::float64);
    manager.CFG_output(1, 2, 0, out_vr);
    manager.CFG_steps(1, 2, 1);
    manager.CFG_source_network_information_UDP(1, 1, ip, port);
    manager.CFG_target_network_information_UDP(1, 2, my_ip, my_port);
    wait_for([] { return acks >= 9; }, "the configuration was not acknowledged");
    manager.STC_prepare(1, DcpState::CONFIGURATION);
    wait_state(DcpState::PREPARED, "no PREPARED");
    manager.STC_configure(1, DcpState::PREPARED);
    wait_state(DcpState::CONFIGURED, "no CONFIGURED");
    double u = input_at(0);
    manager.DAT_input_output(1, (uint8_t *)&u, 8);
    manager.STC_run(1, DcpState::CONFIGURED, 0);
    wait_state(DcpState::SYNCHRONIZED, "no SYNCHRONIZED");
    manager.STC_run(1, DcpState::SYNCHRONIZED, 0);
    wait_state(DcpState::RUNNING, "no RUNNING");

    if (nrt) {
        for (uint64_t k = 0; k < steps; k++) {
            u = input_at(k);
            manager.DAT_input_output(1, (uint8_t *)&u, 8);
            int before;
            {
                std::lock_guard<std::mutex> held(lock);
                before = outputs;
            }
            manager.STC_do_step(1, DcpState::RUNNING, 1);
            wait_state(DcpState::COMPUTED, "no COMPUTED after STC_do_step");
            manager.STC_send_outputs(1, DcpState::COMPUTED);
            wait_for([before] { return state == DcpState::RUNNING && outputs > before; }, "no outputs after STC_send_outputs");
            std::printf("%llu %.17g\n", (unsigned long long)k, last_output);
        }
    } else {
        const auto end = std::chrono::steady_clock::now() +
                         std::chrono::microseconds((int64_t)(1e6 * steps * res.numerator / res.denominator));
        int seen = 0;
        while (std::chrono::steady_clock::now() < end) {
            std::unique_lock<std::mutex> held(lock);
            changed.wait_for(held, std::chrono::milliseconds(50), [seen] { return outputs > seen; });
            if (outputs > seen) {
                seen = outputs;
                std::printf("%d %.17g\n", seen, last_output);
                held.unlock();
                u = input_at((uint64_t)seen);
                manager.DAT_input_output(1, (uint8_t *)&u, 8);
            }
        }
    }
    manager.STC_stop(1, DcpState::RUNNING);
    wait_state(DcpState::STOPPED, "no STOPPED");
    manager.STC_deregister(1, DcpState::STOPPED);
    wait_state(DcpState::ALIVE, "no ALIVE after STC_deregister");
    std::fflush(stdout);
    std::_Exit(0);
}
