// The JSON of a DDS sample (sample_json.hpp): the generated types' fields walked by codec.hpp's
// visit(), for the subscriber's callback and the tests.
#include "sample_json.hpp"

#include <nlohmann/json.hpp>

#include "ankle/core/limits.hpp"
#include "ankle/core/plan.hpp"
#include "codec.hpp"

namespace ankle::dds {
namespace {

namespace detail {
struct Probe {
  template <class T>
  void operator()(const char*, T&) const {}
};
template <class T>
concept Visitable = requires(T& t) {
  visit(t, Probe{});
};
/// A sequence of IDL structs (not of numbers or strings).
template <class T>
concept VisitableSequence = requires {
  typename T::value_type;
}
&&Visitable<typename T::value_type>;
}  // namespace detail

template <detail::Visitable T>
nlohmann::json to_json(const T& m);

template <class T>
nlohmann::json encode(const T& value) {
  if constexpr (detail::Visitable<T>) {
    return to_json(value);
  } else if constexpr (detail::VisitableSequence<T>) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& e : value)
      a.push_back(to_json(e));
    return a;
  } else {
    return value;
  }
}

template <detail::Visitable T>
nlohmann::json to_json(const T& m) {
  nlohmann::json j = nlohmann::json::object();
  visit(m, [&j](const char* key, const auto& value) { j[key] = encode(value); });
  return j;
}

}  // namespace

template <class T>
std::string sample_json(const T& sample) {
  return to_json(sample).dump();
}

std::string assessment_record_json(const ankle_rehab::Assessment& sample,
                                   const store::AssessmentResult& result) {
  nlohmann::json j = to_json(sample);
  nlohmann::json curves = nlohmann::json::object();
  for (std::size_t i = 0; i < 2; ++i) {
    if (result.curves[i].empty()) continue;
    nlohmann::json points = nlohmann::json::array();
    for (const store::CurvePointDeg& p : result.curves[i])
      points.push_back({p.angle_deg, p.resistance_nm});
    // Named as the sample's directions are (idl_mapping.cpp).
    const core::Limit direction =
        core::rom_direction(core::axis_of(result.motion), i == 0 ? 1 : -1);
    curves[std::string(core::to_string(direction))] = std::move(points);
  }
  j["curves"] = std::move(curves);
  return j.dump();
}

template std::string sample_json(const ankle_rehab::DeviceIdentity&);
template std::string sample_json(const ankle_rehab::DeviceIdentity2&);
template std::string sample_json(const ankle_rehab::DeviceState&);
template std::string sample_json(const ankle_rehab::SessionState&);
template std::string sample_json(const ankle_rehab::TelemetrySample&);
template std::string sample_json(const ankle_rehab::Telemetry&);
template std::string sample_json(const ankle_rehab::RepetitionReport&);
template std::string sample_json(const ankle_rehab::SessionSummary&);
template std::string sample_json(const ankle_rehab::AssessmentDirection&);
template std::string sample_json(const ankle_rehab::Assessment&);
template std::string sample_json(const ankle_rehab::StrengthResult&);
template std::string sample_json(const ankle_rehab::StrengthReport&);
template std::string sample_json(const ankle_rehab::SafetyEvent&);
template std::string sample_json(const ankle_rehab::Heartbeat&);
template std::string sample_json(const ankle_rehab::OutboxRecord&);
template std::string sample_json(const ankle_rehab::OutboxAck&);
template std::string sample_json(const ankle_rehab::ClinicPatient&);

}  // namespace ankle::dds
