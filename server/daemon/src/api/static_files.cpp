// The tablet UI's files from web/: read-only, confined to the directory.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "api/routes.hpp"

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
  res.headers.emplace_back("Content-Security-Policy",
                           "default-src 'self'; connect-src 'self' ws: wss:; img-src 'self' data:");
  return res;
}

}  // namespace ankle::daemon::routes
