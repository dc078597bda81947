#include "server/glintd/auth.h"

#include <openssl/crypto.h>

#include "server/glintd/store.h"

namespace glint::glintd {

Authenticator::Authenticator(AuthOptions options) : options_(std::move(options)) { options_.Check(); }

AuthOutcome Authenticator::Check(const std::string& authorization, Role needed, std::optional<Role>* role) const {
  if (role) role->reset();
  if (authorization.empty()) {
    const bool open_read = needed == Role::kViewer && !options_.read_requires_token;
    return open_read ? AuthOutcome::kAllowed : AuthOutcome::kNoToken;
  }
  static const std::string kBearer = "Bearer ";
  if (authorization.compare(0, kBearer.size(), kBearer) != 0) return AuthOutcome::kBadToken;
  const std::string token = authorization.substr(kBearer.size());
  // Compare digests in constant time, so the answer's timing says nothing about a token.
  const std::string digest = Sha256Hex(token);
  std::optional<Role> found;
  for (const auto& t : options_.tokens) {
    const std::string d = Sha256Hex(t.token);
    if (CRYPTO_memcmp(d.data(), digest.data(), d.size()) == 0) found = t.role;
  }
  if (!found) return AuthOutcome::kBadToken;
  if (role) *role = found;
  return static_cast<int>(*found) >= static_cast<int>(needed) ? AuthOutcome::kAllowed : AuthOutcome::kInsufficientRole;
}

}  // namespace glint::glintd
