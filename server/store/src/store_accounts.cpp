// Accounts: users and their password hashes (Argon2id, libsodium) and bearer tokens (stored as
// hashes, cached in memory by hash). The audit log: store_audit.cpp.
#include <sodium.h>
#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <cctype>

#include "ankle/store/store.hpp"
#include "store_internal.hpp"

namespace ankle::store {
namespace {

using detail::Statement;
using detail::unix_now;

std::array<unsigned char, crypto_generichash_BYTES> token_hash(const std::string& token) {
  std::array<unsigned char, crypto_generichash_BYTES> h{};
  crypto_generichash(h.data(), h.size(), reinterpret_cast<const unsigned char*>(token.data()),
                     token.size(), nullptr, 0);
  return h;
}

/// The Argon2id hash of a password of at least 8 characters (argon2: tens of milliseconds, so
/// never under the store's lock).
std::string password_hash(const std::string& password) {
  if (password.size() < 8) throw StoreError("password must have at least 8 characters");
  char hash[crypto_pwhash_STRBYTES];
  if (crypto_pwhash_str(hash, password.data(), password.size(), crypto_pwhash_OPSLIMIT_INTERACTIVE,
                        crypto_pwhash_MEMLIMIT_INTERACTIVE) != 0)
    throw StoreError("out of memory hashing the password");
  return hash;
}

std::string cache_key(const std::string& token) {
  const auto h = token_hash(token);
  return {reinterpret_cast<const char*>(h.data()), h.size()};
}

}  // namespace

bool valid_user_name(std::string_view name) noexcept {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '-' || c == '.' ||
           c == '@';
  });
}

User Store::add_user(const std::string& name, Role role, const std::string& password) {
  if (!valid_user_name(name))
    throw StoreError("user name must be 1 to 64 letters, digits, '_', '-', '.' or '@'");
  const std::string hash = password_hash(password);
  const std::lock_guard lock(mutex_);
  {
    Statement q(db_, "SELECT 1 FROM users WHERE name = ?");
    if (q.bind(1, name).step()) throw StoreError("user '" + name + "' exists");
  }
  Statement ins(db_, "INSERT INTO users(name, role, password_hash, created_at) VALUES(?,?,?,?)");
  ins.bind_all(name, std::string(to_string(role)), hash, unix_now());
  ins.run();
  return {sqlite3_last_insert_rowid(db_), name, role};
}

std::int64_t Store::user_count() {
  const std::lock_guard lock(mutex_);
  Statement q(db_, "SELECT COUNT(*) FROM users");
  return q.step() ? q.integer(0) : 0;
}

std::optional<User> Store::check_password(const std::string& name, const std::string& password) {
  User u;
  std::string hash;
  {
    const std::lock_guard lock(mutex_);
    Statement q(
        db_, "SELECT id, role, password_hash, disabled_at IS NOT NULL FROM users WHERE name = ?");
    if (q.bind(1, name).step()) {
      u.id = q.integer(0);
      u.name = name;
      u.role = role_from_string(q.text(1)).value_or(Role::observer);
      hash = q.text(2);
      u.disabled = q.integer(3) != 0;
    }
  }
  if (hash.empty()) {
    // An unknown user costs the same verification as a known one: the answer's timing does
    // not tell which user names exist.
    const int never_matches =
        crypto_pwhash_str_verify(dummy_hash().c_str(), password.data(), password.size());
    static_cast<void>(never_matches);
    return std::nullopt;
  }
  // Verified outside the lock: argon2id takes tens of milliseconds by design.
  if (crypto_pwhash_str_verify(hash.c_str(), password.data(), password.size()) != 0)
    return std::nullopt;
  return u;
}

const std::string& Store::dummy_hash() {
  std::call_once(dummy_once_, [this] {
    std::array<unsigned char, 16> raw{};
    randombytes_buf(raw.data(), raw.size());
    char hash[crypto_pwhash_STRBYTES];
    if (crypto_pwhash_str(hash, reinterpret_cast<const char*>(raw.data()), raw.size(),
                          crypto_pwhash_OPSLIMIT_INTERACTIVE,
                          crypto_pwhash_MEMLIMIT_INTERACTIVE) == 0)
      dummy_hash_ = hash;
  });
  return dummy_hash_;
}

IssuedToken Store::issue_token(const User& user, double lifetime_s) {
  std::array<unsigned char, 32> raw{};
  randombytes_buf(raw.data(), raw.size());
  std::array<char, 32 * 2 + 1> hex{};
  sodium_bin2hex(hex.data(), hex.size(), raw.data(), raw.size());
  IssuedToken t{std::string(hex.data()), unix_now() + lifetime_s};
  const auto h = token_hash(t.token);
  const std::lock_guard lock(mutex_);
  Statement del(db_, "DELETE FROM tokens WHERE expires_at < ?");
  del.bind(1, unix_now()).run();
  Statement ins(db_, "INSERT INTO tokens(hash, user_id, expires_at) VALUES(?,?,?)");
  ins.bind_blob(1, h.data(), h.size()).bind(2, user.id).bind(3, t.expires_at).run();
  return t;
}

std::optional<User> Store::user_for_token(const std::string& token) {
  const std::lock_guard lock(mutex_);
  const auto found = find_token(token);
  if (!found) return std::nullopt;
  return found->user;
}

std::optional<double> Store::token_expires_at(const std::string& token) {
  const std::lock_guard lock(mutex_);
  const auto found = find_token(token);
  if (!found) return std::nullopt;
  return found->expires_at;
}

std::optional<Store::CachedToken> Store::find_token(const std::string& token) {
  if (token.empty() || token.size() > 256) return std::nullopt;
  const auto h = token_hash(token);
  const std::string key(reinterpret_cast<const char*>(h.data()), h.size());
  const double now = unix_now();
  // Every API request checks its token: answer from memory (keyed by the hash, never the
  // token) until it expires or this process revokes it.
  {
    const std::lock_guard cache(token_cache_mutex_);
    if (const auto it = token_cache_.find(key); it != token_cache_.end()) {
      if (it->second.expires_at > now) return it->second;
      token_cache_.erase(it);
    }
  }
  Statement q(
      db_,
      "SELECT u.id, u.name, u.role, t.expires_at FROM tokens t JOIN users u ON u.id = t.user_id "
      "WHERE t.hash = ? AND t.expires_at > ? AND u.disabled_at IS NULL");
  q.bind_blob(1, h.data(), h.size()).bind(2, now);
  if (!q.step()) return std::nullopt;
  const CachedToken found{
      User{q.integer(0), q.text(1), role_from_string(q.text(2)).value_or(Role::observer)},
      q.real(3)};
  const std::lock_guard cache(token_cache_mutex_);
  if (token_cache_.size() > 10000) token_cache_.clear();
  token_cache_[key] = found;
  return found;
}

std::optional<User> Store::cached_user_for_token(const std::string& token) {
  if (token.empty() || token.size() > 256) return std::nullopt;
  const auto h = token_hash(token);
  const std::string key(reinterpret_cast<const char*>(h.data()), h.size());
  const double now = unix_now();
  // The cache's own lock, never the store's: a database write of another thread (telemetry,
  // the outbox) made a known client's token unknown here, and its slow body got the short
  // deadline of a stranger's (api.estop_lane, on CI).
  const std::unique_lock lock(token_cache_mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return std::nullopt;
  const auto it = token_cache_.find(key);
  if (it == token_cache_.end() || it->second.expires_at <= now) return std::nullopt;
  return it->second.user;
}

void Store::revoke_token(const std::string& token) {
  const auto h = token_hash(token);
  const std::lock_guard lock(mutex_);
  {
    const std::lock_guard cache(token_cache_mutex_);
    token_cache_.erase(std::string(reinterpret_cast<const char*>(h.data()), h.size()));
  }
  Statement del(db_, "DELETE FROM tokens WHERE hash = ?");
  del.bind_blob(1, h.data(), h.size()).run();
}

std::vector<Account> Store::accounts() {
  const std::lock_guard lock(mutex_);
  Statement q(
      db_, "SELECT id, name, role, disabled_at IS NOT NULL, created_at FROM users ORDER BY name");
  std::vector<Account> out;
  while (q.step())
    out.push_back(
        {User{q.integer(0), q.text(1), role_from_string(q.text(2)).value_or(Role::observer)},
         q.integer(3) != 0, q.real(4)});
  return out;
}

AccountChangeResult Store::change_account(const std::string& name, const AccountChange& change) {
  const std::string hash = change.password ? password_hash(*change.password) : std::string();
  const std::lock_guard lock(mutex_);
  AccountChangeResult out;
  {
    Statement q(db_,
                "SELECT id, role, disabled_at IS NOT NULL, created_at FROM users WHERE name = ?");
    if (!q.bind(1, name).step()) {
      out.refusal = AccountRefusal::no_such_user;
      return out;
    }
    out.account = {User{q.integer(0), name, role_from_string(q.text(1)).value_or(Role::observer)},
                   q.integer(2) != 0, q.real(3)};
  }
  Account& a = out.account;
  const bool disabling = change.disabled.value_or(false) && !a.disabled;
  if (disabling && a.user.role == Role::admin) {
    // Counted and changed under one lock: two admins disabling each other cannot both succeed.
    Statement n(db_, "SELECT COUNT(*) FROM users WHERE role = 'admin' AND disabled_at IS NULL");
    if (n.step() && n.integer(0) <= 1) {
      out.refusal = AccountRefusal::last_admin;
      return out;
    }
  }
  if (change.disabled && *change.disabled != a.disabled) {
    Statement up(db_, "UPDATE users SET disabled_at = ? WHERE id = ?");
    if (*change.disabled)
      up.bind(1, unix_now());
    else
      up.bind_null(1);
    up.bind(2, a.user.id).run();
    a.disabled = *change.disabled;
  }
  if (change.password) {
    Statement up(db_, "UPDATE users SET password_hash = ? WHERE id = ?");
    up.bind_all(hash, a.user.id).run();
  }
  if (disabling || change.password) {
    end_tokens(a.user.id, disabling ? std::string() : change.keep_token);
    out.tokens_ended = true;
  }
  return out;
}

void Store::end_tokens(std::int64_t user_id, const std::string& keep_token) {
  const std::string keep = keep_token.empty() ? std::string() : cache_key(keep_token);
  {
    const std::lock_guard cache(token_cache_mutex_);
    for (auto it = token_cache_.begin(); it != token_cache_.end();)
      it = it->second.user.id == user_id && it->first != keep ? token_cache_.erase(it)
                                                              : std::next(it);
  }
  Statement del(db_, "DELETE FROM tokens WHERE user_id = ? AND hash IS NOT ?");
  del.bind(1, user_id);
  if (keep.empty())
    del.bind_null(2);
  else
    del.bind_blob(2, reinterpret_cast<const unsigned char*>(keep.data()), keep.size());
  del.run();
}

}  // namespace ankle::store
