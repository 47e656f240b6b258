// A node's identity as text fields (node_fields.hpp).
#include "ankle/device/node_fields.hpp"

namespace ankle::daemon {

std::array<log::Field, 8> identity_fields(const canopen::NodeIdentity& id) {
  return {log::Field("device_type", canopen::hex32(id.device_type)),
          log::Field("vendor_id", canopen::hex32(id.vendor_id)),
          log::Field("product_code", canopen::hex32(id.product_code)),
          log::Field("revision", canopen::hex32(id.revision)),
          log::Field("serial_number", canopen::hex32(id.serial_number)),
          log::Field("name", id.device_name),
          log::Field("hardware_version", id.hardware_version),
          log::Field("software_version", id.software_version)};
}

}  // namespace ankle::daemon
