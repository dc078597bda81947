#pragma once
// Bearer tokens with roles. A request carries "Authorization: Bearer <token>"; the
// route names the role it needs (GET: viewer, changes: operator, deletes and camera
// settings: admin). No token, no change.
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

 private:
  AuthOptions options_;
};

}  // namespace glint::glintd
