#include "security.hpp"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <ctime>
#include <filesystem>
#include <memory>
#include <regex>
#include <stdexcept>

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
  if (X509_cmp_current_time(X509_get0_notBefore(cert)) > 0)
    fail(file, "is not valid before " + time_text(X509_get0_notBefore(cert)));
  if (X509_cmp_current_time(X509_get0_notAfter(cert)) < 0)
    fail(file, "expired on " + time_text(X509_get0_notAfter(cert)));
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

/// The element's text, or empty.
std::string element(const std::string& xml, const std::string& name) {
  const std::regex re("<" + name + ">\\s*([^<]*?)\\s*</" + name + ">");
  std::smatch m;
  return std::regex_search(xml, m, re) ? m[1].str() : std::string();
}

void check_governance(const std::string& file, const std::string& xml, int domain_id) {
  // Hospitals' own documents may use ranges: only a plain list of ids is checked here.
  if (xml.find("<id_range>") != std::string::npos) return;
  const std::regex id_re("<id>\\s*(\\d+)\\s*</id>");
  std::string ids;
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), id_re); it != std::sregex_iterator();
       ++it) {
    if (std::stoi((*it)[1].str()) == domain_id) return;
    ids += (ids.empty() ? "" : ", ") + (*it)[1].str();
  }
  fail(file, "has no rule for DDS domain " + std::to_string(domain_id) +
                 (ids.empty() ? "" : " (it covers " + ids + ")"));
}

void check_grant(const std::string& file, const std::string& xml, const std::string& subject,
                 const std::string& cert_file) {
  const std::regex grant_re("<grant[^>]*>([\\s\\S]*?)</grant>");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), grant_re);
       it != std::sregex_iterator(); ++it) {
    const std::string grant = (*it)[1].str();
    if (element(grant, "subject_name") != subject) continue;
    const std::string now = utc_now_iso();
    std::string not_before = element(grant, "not_before");
    std::string not_after = element(grant, "not_after");
    // ISO 8601 in one format compares as text.
    if (!not_before.empty() && now < not_before)
      fail(file, "grants " + subject + " only from " + not_before.append(" UTC"));
    if (!not_after.empty() && now > not_after)
      fail(file, "the grant of " + subject + " expired on " + not_after.append(" UTC"));
    return;
  }
  fail(file, "grants nothing to '" + subject + "', the subject of " + cert_file +
                 " (certificate and permissions of different participants?)");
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
    if (!std::filesystem::is_regular_file(*file)) fail(*file, "is missing");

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
              subject_rfc2253(cert.get()), f.certificate);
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
