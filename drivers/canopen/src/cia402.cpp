#include "ankle/canopen/cia402.hpp"

namespace ankle::canopen {
namespace {
bool is(std::uint16_t cw, std::uint16_t mask, std::uint16_t value) {
  return (cw & mask) == value;
}
}  // namespace

std::string_view to_string(PowerState s) noexcept {
  switch (s) {
    case PowerState::not_ready_to_switch_on:
      return "not_ready_to_switch_on";
    case PowerState::switch_on_disabled:
      return "switch_on_disabled";
    case PowerState::ready_to_switch_on:
      return "ready_to_switch_on";
    case PowerState::switched_on:
      return "switched_on";
    case PowerState::operation_enabled:
      return "operation_enabled";
    case PowerState::quick_stop_active:
      return "quick_stop_active";
    case PowerState::fault_reaction_active:
      return "fault_reaction_active";
    case PowerState::fault:
      return "fault";
  }
  return "unknown";
}

PowerState decode_statusword(std::uint16_t sw) noexcept {
  if ((sw & 0x4F) == 0x00) return PowerState::not_ready_to_switch_on;
  if ((sw & 0x4F) == 0x40) return PowerState::switch_on_disabled;
  if ((sw & 0x6F) == 0x21) return PowerState::ready_to_switch_on;
  if ((sw & 0x6F) == 0x23) return PowerState::switched_on;
  if ((sw & 0x6F) == 0x27) return PowerState::operation_enabled;
  if ((sw & 0x6F) == 0x07) return PowerState::quick_stop_active;
  if ((sw & 0x4F) == 0x0F) return PowerState::fault_reaction_active;
  if ((sw & 0x4F) == 0x08) return PowerState::fault;
  return PowerState::not_ready_to_switch_on;  // undefined patterns: treat as not ready
}

std::uint16_t statusword_of(PowerState s) noexcept {
  constexpr std::uint16_t remote = 0x0200;
  switch (s) {
    case PowerState::not_ready_to_switch_on:
      return remote;
    case PowerState::switch_on_disabled:
      return remote | 0x40;
    case PowerState::ready_to_switch_on:
      return remote | 0x31;  // + voltage enabled
    case PowerState::switched_on:
      return remote | 0x33;
    case PowerState::operation_enabled:
      return remote | 0x37;
    case PowerState::quick_stop_active:
      return remote | 0x17;
    case PowerState::fault_reaction_active:
      return remote | 0x1F;
    case PowerState::fault:
      return remote | 0x08;
  }
  return remote;
}

PowerState next_power_state(PowerState s, std::uint16_t cw, std::uint16_t previous) noexcept {
  const bool reset_edge = (cw & 0x80) != 0 && (previous & 0x80) == 0;
  if (s == PowerState::fault) return reset_edge ? PowerState::switch_on_disabled : s;
  if (s == PowerState::fault_reaction_active) return PowerState::fault;
  if (s == PowerState::not_ready_to_switch_on) return PowerState::switch_on_disabled;
  if (cw & 0x80) return s;  // fault-reset bit outside fault: no transition
  const bool disable_voltage = is(cw, 0x02, 0x00);
  const bool quick_stop = is(cw, 0x06, 0x02);
  const bool shutdown = is(cw, 0x07, 0x06);
  const bool switch_on = is(cw, 0x0F, 0x07);
  const bool enable = is(cw, 0x0F, 0x0F);
  switch (s) {
    case PowerState::switch_on_disabled:
      return shutdown ? PowerState::ready_to_switch_on : s;
    case PowerState::ready_to_switch_on:
      if (disable_voltage || quick_stop) return PowerState::switch_on_disabled;
      if (switch_on) return PowerState::switched_on;
      if (enable) return PowerState::operation_enabled;  // 3 + 4 in one step, as drives allow
      return s;
    case PowerState::switched_on:
      if (disable_voltage || quick_stop) return PowerState::switch_on_disabled;
      if (shutdown) return PowerState::ready_to_switch_on;
      if (enable) return PowerState::operation_enabled;
      return s;
    case PowerState::operation_enabled:
      if (disable_voltage) return PowerState::switch_on_disabled;
      if (quick_stop) return PowerState::quick_stop_active;
      if (shutdown) return PowerState::ready_to_switch_on;
      if (switch_on) return PowerState::switched_on;
      return s;
    case PowerState::quick_stop_active:
      return disable_voltage ? PowerState::switch_on_disabled : s;
    default:
      return s;
  }
}

std::uint16_t controlword_towards_enabled(PowerState s, std::uint16_t previous) noexcept {
  switch (s) {
    case PowerState::fault:
      return (previous & controlword::kFaultReset) ? 0 : controlword::kFaultReset;
    case PowerState::not_ready_to_switch_on:
    case PowerState::fault_reaction_active:
    case PowerState::quick_stop_active:
      return controlword::kDisableVoltage;
    case PowerState::switch_on_disabled:
      return controlword::kShutdown;
    case PowerState::ready_to_switch_on:
      return controlword::kSwitchOn;
    case PowerState::switched_on:
    case PowerState::operation_enabled:
      return controlword::kEnableOperation;
  }
  return controlword::kDisableVoltage;
}

}  // namespace ankle::canopen
