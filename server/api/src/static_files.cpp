// The tablet UI's files from web/: read-only, confined to the directory.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "routes.hpp"

namespace ankle::daemon::routes {
namespace {

std::string content_type_of(const std::filesystem::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".ico") return "image/x-icon";
  return "application/octet-stream";
}

/// The page's policy: its own scripts, styles and images only, no plugin, no <base>, no form
/// that submits anywhere, never inside another site's frame (clickjacking the e-stop or the
/// controls), and connections only back to the device: REST to the page's own origin, the
/// WebSocket to the host the browser addressed (CSP's 'self' does not cover ws: in every
/// browser). A Host that is not a plain name or address gets no WebSocket source at all.
std::string content_security_policy(const std::string& host) {
  const bool plain =
      !host.empty() && host.size() <= 255 && std::all_of(host.begin(), host.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '.' || c == '-' ||
               c == ':' || c == '[' || c == ']';
      });
  std::string connect = "'self'";
  if (plain) connect += " ws://" + host + " wss://" + host;
  return "default-src 'self'; connect-src " + connect +
         "; img-src 'self' data:; object-src 'none'; base-uri 'none'; form-action 'none'; "
         "frame-ancestors 'none'";
}

}  // namespace

HttpResponse serve_static(const std::string& web_dir, const HttpRequest& r) {
  if (r.method != "GET" && r.method != "HEAD")
    fail(405, "method_not_allowed", "static files are read-only");
  if (r.path.empty() || r.path[0] != '/') fail(404, "not_found", "no such file");
  std::string rel = r.path == "/" ? "index.html" : r.path.substr(1);
  // No way out of web/: no parent segments, no NUL, no backslash, no control character,
  // nothing absolute. Any file-system error (a name too long, say) is a missing file too.
  const std::filesystem::path p(rel);
  const bool odd = std::any_of(rel.begin(), rel.end(), [](char c) {
    return c == '\\' || static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
  });
  if (odd || p.is_absolute()) fail(404, "not_found", "no such file");
  for (const auto& part : p)
    if (part == ".." || part == "." || part.native().size() > 255)
      fail(404, "not_found", "no such file");
  std::error_code ec;
  const std::filesystem::path root = std::filesystem::weakly_canonical(web_dir, ec);
  if (ec) fail(404, "not_found", "no such file");
  const std::filesystem::path full = std::filesystem::weakly_canonical(root / p, ec);
  if (ec) fail(404, "not_found", "no such file");
  const std::string full_s = full.string(), root_s = root.string() + "/";
  if (full_s.rfind(root_s, 0) != 0 || !std::filesystem::is_regular_file(full, ec) || ec)
    fail(404, "not_found", "no such file");
  std::ifstream in(full, std::ios::binary);
  if (!in) fail(404, "not_found", "no such file");
  std::ostringstream body;
  body << in.rdbuf();
  HttpResponse res{200, content_type_of(full), body.str(), {}};
  res.headers.emplace_back("Content-Security-Policy", content_security_policy(r.host));
  res.headers.emplace_back("X-Frame-Options", "DENY");  // for browsers before frame-ancestors
  return res;
}

}  // namespace ankle::daemon::routes
