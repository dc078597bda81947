#pragma once
// Bearer tokens with roles. A request carries "Authorization: Bearer <token>"; the
// route names the role it needs (GET: viewer, changes: operator, deletes and camera
// settings: admin). No token, no change.
#include <chrono>
#include <map>
#include <mutex>
#include <optional>
#include <string>

#include "server/glintd/options.h"

namespace glint::glintd {

enum class AuthOutcome {
  kAllowed,
  kNoToken,           // 401 "unauthorized": a change (or a read with read_requires_token) without a token
  kBadToken,          // 401 "invalid_token": a token that is not configured, or a malformed header
  kInsufficientRole,  // 403 "forbidden": a valid token whose role is below the route's
};

class Authenticator {
 public:
  explicit Authenticator(AuthOptions options);
  // `authorization`: the header's value ("" when absent). *role gets the token's role.
  AuthOutcome Check(const std::string& authorization, Role needed, std::optional<Role>* role = nullptr) const;
  bool HasTokens() const { return !options_.tokens.empty(); }
  bool ReadRequiresToken() const { return options_.read_requires_token; }

 private:
  AuthOptions options_;
};

// Short-lived tickets for what cannot send an Authorization header: a browser's
// EventSource opens `.../events?ticket=T`. A ticket is 32 random bytes (hex), issued to
// a request that carried a valid token, bound to one session and to that token's role,
// usable (also for the stream's reconnects) until it expires; never stored on disk and
// never logged. Thread-safe.
class TicketBook {
 public:
  explicit TicketBook(std::chrono::seconds lifetime = std::chrono::seconds(60)) : lifetime_(lifetime) {}
  // A new ticket for `session` with `role`.
  std::string Issue(const std::string& session, Role role);
  // The role of a ticket for `session`; nullopt when unknown, expired or for another session.
  std::optional<Role> Check(const std::string& ticket, const std::string& session);
  std::chrono::seconds Lifetime() const { return lifetime_; }

 private:
  struct Entry {
    std::string session;
    Role role = Role::kViewer;
    std::chrono::steady_clock::time_point expires;
  };
  void PruneLocked(std::chrono::steady_clock::time_point now);
  std::chrono::seconds lifetime_;
  std::mutex mu_;
  std::map<std::string, Entry> tickets_;  // keyed by the ticket's SHA-256 (hex)
};

}  // namespace glint::glintd
