#include "ankle/service/boot_refusal.hpp"

#include <cstdio>

#include "ankle/device/log.hpp"

namespace ankle::daemon {

BootRefusal refusal_of(const canopen::BootError& error) {
  BootRefusal r;
  r.node = error.node();
  r.step = error.step();
  r.object = error.object();
  r.abort_code = error.abort_code();
  r.reason = error.reason();
  r.protects = error.protects();
  r.message = error.what();
  return r;
}

std::string abort_code_text(std::uint32_t abort_code) {
  if (abort_code == 0) return {};
  char text[12];
  std::snprintf(text, sizeof text, "0x%08X", abort_code);
  return text;
}

void log_boot_refusal(const BootRefusal& r) {
  log::error("boot_refused", {{"node", r.node},
                              {"step", r.step},
                              {"object", r.object},
                              {"abort_code", abort_code_text(r.abort_code)},
                              {"why", r.message}});
}

}  // namespace ankle::daemon
