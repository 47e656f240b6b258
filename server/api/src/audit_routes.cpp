// The audit log: the entry each answered request leaves (in full when a token or a login
// named the user, else aggregated per address and minute by the store), and GET /audit and
// /audit.csv (admins only) to read it back.
#include <algorithm>
#include <cctype>
#include <sstream>
#include <string_view>

#include "ankle/device/log.hpp"
#include "routes.hpp"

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

/// `value` as one quoted CSV cell, defused for spreadsheets.
std::string csv_cell(std::string_view value) {
  // A spreadsheet takes a cell that starts with = + - @ for a formula, and one that starts
  // with a TAB, CR or LF too once it has trimmed it (OWASP, "CSV injection"): such a cell
  // starts with ' instead. The same rule as web/js/csv.js.
  static constexpr std::string_view kFormulaStarts = "=+-@\t\r\n";
  std::string out = "\"";
  if (!value.empty() && kFormulaStarts.find(value.front()) != std::string_view::npos) out += '\'';
  for (const char ch : value) {
    if (ch == '"') out += '"';
    out += ch;
  }
  return out + '"';
}

HttpResponse audit_csv(Call& c) {
  std::string csv = "id,at_unix_s,username,address,action,target,outcome,detail\n";
  for (const store::AuditEntry& e : entries(c)) {
    std::ostringstream line;
    line.precision(3);
    line << std::fixed << e.id << ',' << e.at << ',' << csv_cell(e.username) << ','
         << csv_cell(e.address) << ',' << csv_cell(e.action) << ',' << csv_cell(e.target) << ','
         << csv_cell(e.outcome) << ',' << csv_cell(e.detail) << '\n';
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
    // Who sent it is known only with a valid token or a login that succeeded: everything else
    // is aggregated per address and minute, so a stranger cannot fill the table. ("-" and "?"
    // are the e-stop's: no token, and a token not known, device_routes.cpp.)
    const bool verified =
        !ctx.username.empty() && ctx.username != "-" && ctx.username != "?" && !ctx.unverified_name;
    if (verified) {
      store.add_audit(e);
    } else {
      store.add_unverified_audit(e);
    }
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
