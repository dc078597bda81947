#include "server/glintd/auth.h"

#include <openssl/crypto.h>
#include <openssl/rand.h>

#include "core/util/error.h"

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

std::string TicketBook::Issue(const std::string& session, Role role) {
  unsigned char bytes[32];
  GLINT_CHECK(RAND_bytes(bytes, sizeof(bytes)) == 1, "RAND_bytes failed");
  static const char* kHex = "0123456789abcdef";
  std::string ticket;
  for (unsigned char b : bytes) {
    ticket += kHex[b >> 4];
    ticket += kHex[b & 15];
  }
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(mu_);
  PruneLocked(now);
  tickets_[Sha256Hex(ticket)] = Entry{session, role, now + lifetime_};
  return ticket;
}

std::optional<Role> TicketBook::Check(const std::string& ticket, const std::string& session) {
  const std::string key = Sha256Hex(ticket);
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(mu_);
  PruneLocked(now);
  const auto it = tickets_.find(key);
  if (it == tickets_.end() || it->second.session != session) return std::nullopt;
  return it->second.role;
}

void TicketBook::PruneLocked(std::chrono::steady_clock::time_point now) {
  for (auto it = tickets_.begin(); it != tickets_.end();) it = it->second.expires <= now ? tickets_.erase(it) : std::next(it);
}

}  // namespace glint::glintd
