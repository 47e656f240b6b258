#include "security.hpp"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <charconv>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <vector>

namespace ankle::dds {
namespace {

template <auto Free>
struct Deleter {
  template <typename T>
  void operator()(T* p) const noexcept {
    Free(p);
  }
};
using Bio = std::unique_ptr<BIO, Deleter<BIO_free_all>>;
using Cert = std::unique_ptr<X509, Deleter<X509_free>>;
using Key = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY_free>>;
using Store = std::unique_ptr<X509_STORE, Deleter<X509_STORE_free>>;
using StoreCtx = std::unique_ptr<X509_STORE_CTX, Deleter<X509_STORE_CTX_free>>;
using Pkcs7 = std::unique_ptr<PKCS7, Deleter<PKCS7_free>>;

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  ERR_clear_error();
  throw std::runtime_error("DDS security: " + file + ": " + what);
}

/// OpenSSL's reason for the last failure, or `fallback`.
std::string openssl_reason(const char* fallback) {
  const unsigned long e = ERR_get_error();
  if (e == 0) return fallback;
  char text[256];
  ERR_error_string_n(e, text, sizeof text);
  return text;
}

Bio open_file(const std::string& file) {
  Bio bio(BIO_new_file(file.c_str(), "r"));
  if (!bio) fail(file, "cannot be read (" + openssl_reason("no such file") + ")");
  return bio;
}

Cert read_cert(const std::string& file) {
  Bio bio = open_file(file);
  Cert cert(PEM_read_bio_X509(bio.get(), nullptr, nullptr, nullptr));
  if (!cert) fail(file, "is not a PEM certificate");
  return cert;
}

std::string time_text(const ASN1_TIME* t) {
  Bio bio(BIO_new(BIO_s_mem()));
  if (!bio || ASN1_TIME_print(bio.get(), t) != 1) return "?";
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

std::string subject_rfc2253(X509* cert) {
  Bio bio(BIO_new(BIO_s_mem()));
  if (!bio || X509_NAME_print_ex(bio.get(), X509_get_subject_name(cert), 0, XN_FLAG_RFC2253) < 0)
    return "";
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

void check_valid_now(const std::string& file, X509* cert) {
  const int from = X509_cmp_current_time(X509_get0_notBefore(cert));
  const int until = X509_cmp_current_time(X509_get0_notAfter(cert));
  if (from == 0 || until == 0) fail(file, "has a validity time that cannot be read");
  if (from > 0) fail(file, "is not valid before " + time_text(X509_get0_notBefore(cert)));
  if (until < 0) fail(file, "expired on " + time_text(X509_get0_notAfter(cert)));
}

Store store_of(X509* ca) {
  Store store(X509_STORE_new());
  if (!store || X509_STORE_add_cert(store.get(), ca) != 1)
    throw std::runtime_error("DDS security: out of memory");
  return store;
}

/// The signed text of an S/MIME document, verified against `ca`.
std::string verified_text(const std::string& file, X509* ca, const std::string& ca_file) {
  Bio in = open_file(file);
  BIO* content_raw = nullptr;
  Pkcs7 p7(SMIME_read_PKCS7(in.get(), &content_raw));
  const Bio content(content_raw);
  if (!p7) fail(file, "is not an S/MIME signed document (" + openssl_reason("unreadable") + ")");
  const Store store = store_of(ca);
  Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content.get(), out.get(), PKCS7_TEXT) != 1)
    fail(file, "is not signed by " + ca_file + " (" + openssl_reason("verification failed") + ")");
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

std::string utc_now_iso() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  (void)gmtime_r(&now, &utc);
  char text[32];
  (void)std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%S", &utc);
  return text;
}

/// The document without its comments: a rule or a grant in a comment is no rule.
std::string without_comments(const std::string& xml) {
  std::string out;
  out.reserve(xml.size());
  std::size_t at = 0;
  while (at < xml.size()) {
    const std::size_t open = xml.find("<!--", at);
    if (open == std::string::npos) break;
    out.append(xml, at, open - at);
    const std::size_t close = xml.find("-->", open + 4);
    if (close == std::string::npos) return out;  // an unterminated comment runs to the end
    at = close + 3;
  }
  if (at < xml.size()) out.append(xml, at, std::string::npos);
  return out;
}

/// The texts of every <name>...</name> in `xml`, in order (no nesting of the same name).
/// Plain string search, no regex: a file of any size costs linear time and no recursion.
std::vector<std::string> elements(const std::string& xml, const std::string& name) {
  std::vector<std::string> out;
  const std::string open = "<" + name;
  const std::string close = "</" + name + ">";
  std::size_t at = 0;
  while ((at = xml.find(open, at)) != std::string::npos) {
    const std::size_t after = at + open.size();
    if (after >= xml.size() || (xml[after] != '>' && xml[after] != ' ' && xml[after] != '\t' &&
                                xml[after] != '\n' && xml[after] != '\r')) {
      at = after;  // <name_more>: another element
      continue;
    }
    const std::size_t body = xml.find('>', after);
    if (body == std::string::npos) break;
    const std::size_t end = xml.find(close, body + 1);
    if (end == std::string::npos) break;
    out.push_back(xml.substr(body + 1, end - body - 1));
    at = end + close.size();
  }
  return out;
}

std::string trimmed(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return "";
  return s.substr(first, s.find_last_not_of(" \t\r\n") - first + 1);
}

/// XML's predefined entities decoded, as the plugins' parser decodes them.
std::string decoded(const std::string& s) {
  static const std::pair<const char*, char> kEntities[] = {
      {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
  std::string out;
  for (std::size_t i = 0; i < s.size();) {
    bool replaced = false;
    for (const auto& [entity, c] : kEntities)
      if (s.compare(i, std::strlen(entity), entity) == 0) {
        out += c;
        i += std::strlen(entity);
        replaced = true;
        break;
      }
    if (!replaced) out += s[i++];
  }
  return out;
}

std::optional<long> number(const std::string& text) {
  const std::string s = trimmed(text);
  long v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) return std::nullopt;
  return v;
}

/// Whether a <domains> list (ids and ranges) holds `domain_id`; `ids` collects what it holds,
/// for the message.
bool covers(const std::string& file, const std::string& domains, int domain_id, std::string& ids) {
  bool found = false;
  for (const std::string& id : elements(domains, "id")) {
    const auto v = number(id);
    if (!v) fail(file, "has a domain id that is not a number: '" + trimmed(id) + "'");
    ids += (ids.empty() ? "" : ", ") + std::to_string(*v);
    found = found || *v == domain_id;
  }
  for (const std::string& range : elements(domains, "id_range")) {
    const auto mins = elements(range, "min"), maxs = elements(range, "max");
    const auto lo = mins.empty() ? std::optional<long>(0) : number(mins.front());
    const auto hi = maxs.empty() ? std::optional<long>(232) : number(maxs.front());
    if (!lo || !hi) fail(file, "has a domain id_range whose bounds are not numbers");
    ids += (ids.empty() ? "" : ", ") + std::to_string(*lo) + ".." + std::to_string(*hi);
    found = found || (*lo <= domain_id && domain_id <= *hi);
  }
  return found;
}

void check_governance(const std::string& file, const std::string& signed_text, int domain_id) {
  const std::string xml = without_comments(signed_text);
  std::string ids;
  for (const std::string& rule : elements(xml, "domain_rule"))
    for (const std::string& domains : elements(rule, "domains"))
      if (covers(file, domains, domain_id, ids)) return;
  fail(file, "has no rule for DDS domain " + std::to_string(domain_id) +
                 (ids.empty() ? "" : " (it covers " + ids + ")"));
}

/// ISO 8601 as the grants write it (YYYY-MM-DDThh:mm:ss), a trailing Z allowed; other time
/// zones are refused rather than misread.
std::string grant_time(const std::string& file, const std::string& text) {
  std::string s = trimmed(text);
  if (!s.empty() && s.back() == 'Z') s.pop_back();
  if (s.size() != 19 || s[4] != '-' || s[7] != '-' || s[10] != 'T' || s[13] != ':' || s[16] != ':')
    fail(file,
         "has a grant validity '" + trimmed(text) + "' that is not UTC as YYYY-MM-DDThh:mm:ss");
  return s;
}

void check_grant(const std::string& file, const std::string& signed_text,
                 const std::string& subject, const std::string& cert_file, int domain_id) {
  const std::string xml = without_comments(signed_text);
  std::string refusal;
  for (const std::string& grant : elements(xml, "grant")) {
    const auto names = elements(grant, "subject_name");
    if (names.empty() || decoded(trimmed(names.front())) != subject) continue;
    // A subject may have several grants: the first one valid now, for this domain, counts.
    const std::string now = utc_now_iso();
    const auto before = elements(grant, "not_before"), after = elements(grant, "not_after");
    const std::string not_before = before.empty() ? "" : grant_time(file, before.front());
    const std::string not_after = after.empty() ? "" : grant_time(file, after.front());
    std::string ids;
    bool in_domain = false;
    for (const std::string& domains : elements(grant, "domains"))
      in_domain = covers(file, domains, domain_id, ids) || in_domain;
    // ISO 8601 in one format compares as text.
    if (!not_before.empty() && now < not_before) {
      refusal = "grants " + subject + " only from ";
      refusal += not_before + " UTC";
    } else if (!not_after.empty() && now > not_after) {
      refusal = "the grant of " + subject + " expired on ";
      refusal += not_after + " UTC";
    } else if (!in_domain) {
      refusal = "grants " + subject + " nothing on DDS domain " + std::to_string(domain_id) +
                (ids.empty() ? "" : " (only " + ids + ")");
    } else {
      return;
    }
  }
  if (!refusal.empty()) fail(file, refusal);
  fail(file, "grants nothing to '" + subject + "', the subject of " + cert_file +
                 " (certificate and permissions of different participants?)");
}

void check_key_private(const std::string& file) {
  const auto perms = std::filesystem::status(file).permissions();
  using std::filesystem::perms;
  if ((perms & (perms::group_all | perms::others_all)) != perms::none)
    fail(file, "can be read by others than its owner: make it private (chmod 600)");
}

}  // namespace

SecurityFiles security_files(const std::string& dir) {
  // Absolute: the plugins read them later, by URI.
  const std::filesystem::path d = std::filesystem::absolute(dir);
  SecurityFiles f;
  f.identity_ca = (d / "identity_ca.pem").string();
  f.certificate = (d / "cert.pem").string();
  f.private_key = (d / "key.pem").string();
  f.permissions_ca = (d / "permissions_ca.pem").string();
  f.governance = (d / "governance.p7s").string();
  f.permissions = (d / "permissions.p7s").string();
  return f;
}

void check_security_files(const SecurityFiles& f, int domain_id) {
  for (const std::string* file : {&f.identity_ca, &f.certificate, &f.private_key, &f.permissions_ca,
                                  &f.governance, &f.permissions})
    if (!std::filesystem::exists(*file))
      fail(*file, "is missing");
    else if (!std::filesystem::is_regular_file(*file))
      fail(*file, "is not a file");
  check_key_private(f.private_key);

  const Cert identity_ca = read_cert(f.identity_ca);
  check_valid_now(f.identity_ca, identity_ca.get());
  const Cert cert = read_cert(f.certificate);
  check_valid_now(f.certificate, cert.get());
  {
    const Store store = store_of(identity_ca.get());
    const StoreCtx ctx(X509_STORE_CTX_new());
    if (!ctx || X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr) != 1)
      throw std::runtime_error("DDS security: out of memory");
    if (X509_verify_cert(ctx.get()) != 1)
      fail(f.certificate, std::string("is not signed by ") + f.identity_ca + " (" +
                              X509_verify_cert_error_string(X509_STORE_CTX_get_error(ctx.get())) +
                              ")");
  }
  {
    Bio bio = open_file(f.private_key);
    const Key key(PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
    if (!key) fail(f.private_key, "is not a PEM private key (or it is encrypted)");
    if (X509_check_private_key(cert.get(), key.get()) != 1)
      fail(f.private_key, "is not the key of " + f.certificate);
  }

  const Cert permissions_ca = read_cert(f.permissions_ca);
  check_valid_now(f.permissions_ca, permissions_ca.get());
  check_governance(f.governance,
                   verified_text(f.governance, permissions_ca.get(), f.permissions_ca), domain_id);
  check_grant(f.permissions, verified_text(f.permissions, permissions_ca.get(), f.permissions_ca),
              subject_rfc2253(cert.get()), f.certificate, domain_id);
}

std::vector<std::pair<std::string, std::string>> security_file_properties(const SecurityFiles& f) {
  const std::string auth = "dds.sec.auth.builtin.PKI-DH.";
  const std::string access = "dds.sec.access.builtin.Access-Permissions.";
  return {{auth + "identity_ca", "file://" + f.identity_ca},
          {auth + "identity_certificate", "file://" + f.certificate},
          {auth + "private_key", "file://" + f.private_key},
          {access + "permissions_ca", "file://" + f.permissions_ca},
          {access + "governance", "file://" + f.governance},
          {access + "permissions", "file://" + f.permissions}};
}

const std::vector<std::pair<std::string, std::string>>& security_plugins() {
  static const std::vector<std::pair<std::string, std::string>> kPlugins = {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"}};
  return kPlugins;
}

}  // namespace ankle::dds
