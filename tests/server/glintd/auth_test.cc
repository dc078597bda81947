#include "server/glintd/auth.h"

#include <gtest/gtest.h>

#include "core/util/error.h"

namespace glint::glintd {
namespace {

AuthOptions ThreeTokens() {
  AuthOptions o;
  o.tokens = {{"viewer-token-0123456789", Role::kViewer, "obs"},
              {"operator-token-0123456789", Role::kOperator, "tablet"},
              {"admin-token-0123456789", Role::kAdmin, "lead"}};
  return o;
}

TEST(Authenticator, RolesAreOrdered) {
  Authenticator a(ThreeTokens());
  std::optional<Role> role;
  EXPECT_EQ(a.Check("Bearer operator-token-0123456789", Role::kOperator, &role), AuthOutcome::kAllowed);
  EXPECT_EQ(*role, Role::kOperator);
  EXPECT_EQ(a.Check("Bearer operator-token-0123456789", Role::kViewer), AuthOutcome::kAllowed);
  EXPECT_EQ(a.Check("Bearer operator-token-0123456789", Role::kAdmin), AuthOutcome::kInsufficientRole);
  EXPECT_EQ(a.Check("Bearer viewer-token-0123456789", Role::kOperator), AuthOutcome::kInsufficientRole);
  EXPECT_EQ(a.Check("Bearer admin-token-0123456789", Role::kAdmin), AuthOutcome::kAllowed);
}

TEST(Authenticator, NoTokenNoChange) {
  Authenticator a(ThreeTokens());
  EXPECT_EQ(a.Check("", Role::kViewer), AuthOutcome::kAllowed);  // reads are open by default
  EXPECT_EQ(a.Check("", Role::kOperator), AuthOutcome::kNoToken);
  EXPECT_EQ(a.Check("", Role::kAdmin), AuthOutcome::kNoToken);
  EXPECT_EQ(a.Check("Bearer wrong-token-0123456789", Role::kViewer), AuthOutcome::kBadToken);
  EXPECT_EQ(a.Check("Bearer operator-token-012345678", Role::kOperator), AuthOutcome::kBadToken);  // a prefix
  EXPECT_EQ(a.Check("Basic b3BlcmF0b3I=", Role::kOperator), AuthOutcome::kBadToken);
  EXPECT_EQ(a.Check("operator-token-0123456789", Role::kOperator), AuthOutcome::kBadToken);
  AuthOptions closed = ThreeTokens();
  closed.read_requires_token = true;
  EXPECT_EQ(Authenticator(closed).Check("", Role::kViewer), AuthOutcome::kNoToken);
  // Without any token configured the daemon is read-only.
  Authenticator none{AuthOptions{}};
  EXPECT_FALSE(none.HasTokens());
  EXPECT_EQ(none.Check("", Role::kOperator), AuthOutcome::kNoToken);
  EXPECT_EQ(none.Check("Bearer anything-at-all-12345", Role::kOperator), AuthOutcome::kBadToken);
}

TEST(Authenticator, RefusesWeakOrDuplicateTokens) {
  AuthOptions o;
  o.tokens = {{"short", Role::kAdmin, ""}};
  EXPECT_THROW(Authenticator{o}, InputError);
  o.tokens = {{"same-token-0123456789", Role::kAdmin, ""}, {"same-token-0123456789", Role::kViewer, ""}};
  EXPECT_THROW(Authenticator{o}, InputError);
}

TEST(TicketBook, ATicketIsForOneSessionAndExpires) {
  TicketBook book(std::chrono::seconds(60));
  const std::string t = book.Issue("s1", Role::kOperator);
  EXPECT_EQ(t.size(), 64u);
  EXPECT_EQ(book.Check(t, "s1"), Role::kOperator);
  EXPECT_EQ(book.Check(t, "s1"), Role::kOperator);  // reusable while it lives (EventSource reconnects)
  EXPECT_EQ(book.Check(t, "s2"), std::nullopt);
  EXPECT_EQ(book.Check(t + "0", "s1"), std::nullopt);
  EXPECT_EQ(book.Check("", "s1"), std::nullopt);
  EXPECT_NE(book.Issue("s1", Role::kViewer), t);
  TicketBook expired(std::chrono::seconds(0));  // expires as it is issued
  EXPECT_EQ(expired.Check(expired.Issue("s1", Role::kAdmin), "s1"), std::nullopt);
}

}  // namespace
}  // namespace glint::glintd
