// ankle-dds-latency: telemetry publish-to-receive latency over DDS on the loopback profile.
// A child process subscribes to ankle_rehab_Telemetry; the parent feeds the real publisher
// (ankle::dds::DdsPublisher) with typed telemetry notifications at the daemon's 100 Hz, each
// stamped with the wall clock. A batch is written when its newest sample arrives, so the latency of
// a batch is its arrival minus the newest sample's stamp: the publisher thread's hand-over,
// serialisation, UDP on 127.0.0.1 and delivery. Run it in a private network namespace
// (bench/README.md): ANKLE_IN_NETNS=1 scripts/netns.sh build/bin/ankle-dds-latency
// With --security DIR (a directory of scripts/dds-security-init.sh) the publisher joins with
// DIR/device and the subscriber with DIR/monitor on the secure loopback profile: the same
// path, authenticated and encrypted.
#include <sys/wait.h>

#include <unistd.h>
#include <csignal>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "CLI/CLI.hpp"
#include "ankle/dds/dds.hpp"
#include "latency_summary.hpp"

namespace {

double unix_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

int subscribe(const ankle::dds::DdsOptions& options, double seconds, int write_fd) {
  // `seconds`: the publisher's discovery wait and publishing time.
  std::mutex mutex;
  std::vector<double> latencies_s;
  latencies_s.reserve(100000);
  {
    const ankle::dds::DdsSubscriber sub(
        options, {"ankle_rehab_Telemetry"}, [&](const std::string&, const std::string& text) {
          const double arrived = unix_now_s();
          const nlohmann::json batch = nlohmann::json::parse(text);
          const auto& samples = batch.at("samples");
          if (samples.empty()) return;
          const std::lock_guard lock(mutex);
          latencies_s.push_back(arrived - samples.back().at("sample_unix_s").get<double>());
        });
    const char ready = 'r';
    (void)!write(write_fd, &ready, 1);
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds + 2.0));
  }
  const bool none = latencies_s.empty();
  nlohmann::json out = {{"batches_received", latencies_s.size()}};
  out.update(ankle::bench::latency_summary_ms(std::move(latencies_s)));
  std::cout << out.dump() << std::endl;
  return none ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("ankle-dds-latency: DDS telemetry publish-to-receive latency on loopback");
  ankle::dds::DdsOptions options;
  options.domain_id = 150;
  double seconds = 10.0, rate_hz = 100.0;
  app.add_option("--seconds", seconds, "how long to publish")->check(CLI::Range(1.0, 600.0));
  app.add_option("--rate-hz", rate_hz, "telemetry notifications a second")
      ->check(CLI::Range(1.0, 1000.0));
  app.add_option("--domain", options.domain_id, "DDS domain id")->check(CLI::Range(0, 232));
  std::string security;
  app.add_option("--security", security,
                 "DDS Security: a directory of scripts/dds-security-init.sh (device publishes, "
                 "monitor subscribes)");
  CLI11_PARSE(app, argc, argv);
  ankle::dds::DdsOptions publisher_options = options;
  // Discovery, and with security the handshake of both participants.
  const double discovery_s = security.empty() ? 1.0 : 3.0;
  if (!security.empty()) {
    options.participant_profile = publisher_options.participant_profile = "ankle_secure_loopback";
    options.security_dir = security + "/monitor";
    publisher_options.security_dir = security + "/device";
  }

  int pipe_fds[2];
  if (pipe(pipe_fds) != 0) return 1;
  const pid_t child = fork();
  if (child < 0) return 1;
  if (child == 0) {
    close(pipe_fds[0]);
    _exit(subscribe(options, discovery_s + seconds, pipe_fds[1]));
  }
  close(pipe_fds[1]);
  char ready = 0;
  if (read(pipe_fds[0], &ready, 1) != 1) {
    std::cerr << "ankle-dds-latency: the subscriber did not start\n";
    return 1;
  }
  try {
    ankle::dds::DeviceIdentity id;
    id.device_id = "latency-bench";
    ankle::dds::DdsPublisher pub(publisher_options, id);
    std::this_thread::sleep_for(std::chrono::duration<double>(discovery_s));
    const auto period = std::chrono::duration<double>(1.0 / rate_hz);
    auto next = std::chrono::steady_clock::now();
    const auto n = static_cast<long>(seconds * rate_hz);
    ankle::session::TelemetryNotice notice;
    notice.sample.state = ankle::control::SessionState::running;
    notice.sample.session_id = 1;
    for (long k = 0; k < n; ++k) {
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      std::this_thread::sleep_until(next);
      notice.sample.t_s = static_cast<double>(k) / rate_hz;
      notice.sample_unix_s = unix_now_s();
      pub.notify(notice);
    }
    pub.flush(std::chrono::milliseconds(1000));
  } catch (const std::exception& e) {
    std::cerr << "ankle-dds-latency: " << e.what() << '\n';
    kill(child, SIGTERM);
    waitpid(child, nullptr, 0);
    return 1;
  }
  int status = 0;
  waitpid(child, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}
