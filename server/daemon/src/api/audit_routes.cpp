// The audit log: the entry each answered request leaves, and GET /audit and /audit.csv
// (admins only) to read it back.
#include <algorithm>
#include <cctype>
#include <sstream>

#include "ankle/daemon/log.hpp"
#include "api/routes.hpp"

namespace ankle::daemon::routes {
namespace {

/// The newest entries, `limit` of them (1..10000, 200 by default), before the id `before`.
std::vector<store::AuditEntry> entries(Call& c) {
  c.need(Role::admin);
  const HttpRequest& r = c.request;
  int limit = 200;
  std::int64_t before = 0;
  if (r.query.count("limit") != 0) {
    const std::string& l = r.query.at("limit");
    if (l.empty() || l.size() > 5 || !std::all_of(l.begin(), l.end(), ::isdigit) ||
        std::stoi(l) < 1 || std::stoi(l) > 10000)
      fail(422, "out_of_range", "limit must lie in 1..10000", "limit");
    limit = std::stoi(l);
  }
  if (r.query.count("before") != 0) before = id_of(r.query.at("before"), "audit entry");
  return c.api.store.audit(limit, before);
}

HttpResponse audit(Call& c) {
  json out = json::array();
  for (const store::AuditEntry& e : entries(c))
    out.push_back({{"id", e.id},
                   {"at", e.at},
                   {"username", e.username},
                   {"address", e.address},
                   {"action", e.action},
                   {"target", e.target},
                   {"outcome", e.outcome},
                   {"detail", e.detail}});
  return json_response(200, out);
}

HttpResponse audit_csv(Call& c) {
  auto csv_field = [](const std::string& v) {
    std::string out = "\"";
    for (const char ch : v)
      out += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    // A leading =, +, - or @ would be a formula to a spreadsheet.
    if (!v.empty() && std::string("=+-@").find(v[0]) != std::string::npos) out.insert(1, "'");
    return out + "\"";
  };
  std::string csv = "id,at_unix_s,username,address,action,target,outcome,detail\n";
  for (const store::AuditEntry& e : entries(c)) {
    std::ostringstream line;
    line.precision(3);
    line << std::fixed << e.id << ',' << e.at << ',' << csv_field(e.username) << ','
         << csv_field(e.address) << ',' << csv_field(e.action) << ',' << csv_field(e.target) << ','
         << csv_field(e.outcome) << ',' << csv_field(e.detail) << '\n';
    csv += line.str();
  }
  HttpResponse res{200, "text/csv; charset=utf-8", csv, {}};
  res.headers.emplace_back("Content-Disposition", "attachment; filename=\"audit.csv\"");
  return res;
}

}  // namespace

void write_audit(store::Store& store, const HttpRequest& r, const AuditContext& ctx,
                 const HttpResponse& res, const std::string& outcome) noexcept {
  try {
    // The action is the route with its ids as {id}; the target is those ids.
    std::string action = r.method + " ", target;
    for (const std::string& part : split_path(r.path)) {
      const bool id =
          !part.empty() && part.size() <= 18 && std::all_of(part.begin(), part.end(), ::isdigit);
      action += "/" + (id ? std::string("{id}") : part.substr(0, 64));
      if (id) target += (target.empty() ? "" : ",") + part;
    }
    store::AuditEntry e;
    e.username = ctx.username;
    e.address = r.remote;
    e.action = action.substr(0, 200);
    e.target = target;
    e.outcome = std::to_string(res.status) + (outcome.empty() ? "" : " " + outcome);
    e.detail = ctx.detail.substr(0, 2000);
    store.add_audit(e);
  } catch (const std::exception& e) {
    // The action has happened either way; a lost audit line is reported, not fatal.
    log::error("audit_write_failed", {{"path", r.path}, {"error", e.what()}});
  }
}

void add_audit_routes(Router& router) {
  router.add("GET", {"audit"}, Lane::light, audit);
  router.add("GET", {"audit.csv"}, Lane::heavy, audit_csv);
}

}  // namespace ankle::daemon::routes
