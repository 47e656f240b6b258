#include "device_body.hpp"

#include "device_json.hpp"

namespace ankle::daemon::routes {
namespace {

constexpr double kReuseAgeS = 0.02;  ///< two hub periods, as the I/O threads' bound

}  // namespace

DeviceBodyCache::DeviceBodyCache(const DeviceService& device)
    : device_(device), nodes_(nodes_json(device.status())) {}

std::shared_ptr<const std::string> DeviceBodyCache::current(double max_age_s) const noexcept {
  std::shared_ptr<const Body> b = body_.load(std::memory_order_acquire);
  if (!b) return nullptr;
  if (device_.refusal() == nullptr &&
      (b->version != device_.status_version() || device_.now_s() - b->built_s > max_age_s))
    return nullptr;
  return {b, &b->text};
}

std::shared_ptr<const std::string> DeviceBodyCache::build() const {
  const DeviceStatus status = device_.status();
  // Another worker built this version meanwhile (requests that missed together): reuse it,
  // if it is young (a stalled hub changes no version, and "live" must still turn false).
  if (std::shared_ptr<const Body> kept = body_.load(std::memory_order_acquire);
      kept && status.refusal == nullptr && kept->version == status.version &&
      status.built_s - kept->built_s <= kReuseAgeS)
    return {kept, &kept->text};
  auto b = std::make_shared<Body>();
  b->version = status.version;
  b->built_s = status.built_s;
  b->text = device_json(status, &nodes_).dump();
  std::shared_ptr<const Body> built = std::move(b);
  body_.store(built, std::memory_order_release);
  return {built, &built->text};
}

}  // namespace ankle::daemon::routes
