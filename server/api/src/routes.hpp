// The REST resources: each resource's file registers its endpoints (router.hpp) as a component
// (components.hpp), working on the call and context of call.hpp and the rules of
// domain_rules.hpp; the static files beside them.
#pragma once

#include <string>

#include "ankle/api/static_files.hpp"
#include "ankle/http/http_values.hpp"
#include "call.hpp"
#include "domain_rules.hpp"
#include "router.hpp"

namespace ankle::daemon::routes {

// --- The resources without state of their own register their endpoints with these (a
// RoutesOnly component each); auth, users, device and the WebSocket are components of their own.
void add_patient_routes(Router& router);
void add_plan_routes(Router& router);
void add_session_routes(Router& router);
void add_assessment_routes(Router& router);
void add_audit_routes(Router& router);
void add_fhir_routes(Router& router);
void add_clinic_history_routes(Router& router);
void add_goal_routes(Router& router);
void add_library_routes(Router& router);
/// POST /patients/{id}/clinic-duplicate/confirm (patient_clinic_routes.cpp), added by
/// add_patient_routes.
void add_patient_clinic_routes(Router& router);

/// The patient as the API shows them, with their place in the clinic ("clinic": the robot that
/// registered them, their possible duplicates on other robots; patient_clinic_routes.cpp).
json patient_with_clinic(Call& c, const store::Patient& p);

/// The plan a library plan gives a patient today, and its progression's step (none without a
/// progression): each direction widened by the steps taken, held at the patient's limits less
/// the planning margin (library_routes.cpp).
struct TodayPlan {
  core::PlanSpec plan;
  std::optional<store::ProtocolStep> step;
};
TodayPlan library_today(Call& c, const store::LibraryPlan& lib, const store::Patient& patient);

}  // namespace ankle::daemon::routes
