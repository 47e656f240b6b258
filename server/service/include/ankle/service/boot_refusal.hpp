// A device the master refused at boot (canopen::BootError), kept as a value: `ankled` goes on
// serving with it (GET /device and /health say refused and why, every command is refused), and
// `ankled run` prints it and exits non-zero. Both log it the same way (docs/can.md, "What the
// master checks").
#pragma once

#include <cstdint>
#include <string>

#include "ankle/canopen/master.hpp"

namespace ankle::daemon {

struct BootRefusal {
  int node = 0;
  std::string step;    ///< the boot step that refused ("identify", "master-heartbeat", …)
  std::string object;  ///< "0x1016:01"; empty where no object is involved (no boot-up)
  std::uint32_t abort_code = 0;  ///< the CiA 301 SDO abort code; 0: not an SDO abort
  std::string reason;            ///< why, without node, step and object
  std::string protects;          ///< what the object protects against; empty if not said
  std::string message;           ///< the whole sentence, as the CLI prints it
};

[[nodiscard]] BootRefusal refusal_of(const canopen::BootError& error);

/// `event=boot_refused node=… step=… object=… abort_code=… why=…`, for the journal and the
/// integrator's tools.
void log_boot_refusal(const BootRefusal& refusal);

/// "0x06020000", or empty for no abort code.
[[nodiscard]] std::string abort_code_text(std::uint32_t abort_code);

}  // namespace ankle::daemon
