// Bad input over real HTTP on 127.0.0.1: every class of malformed request is a 4xx with
// a stable error code and a message that is well-formed UTF-8, never a 500; the stored
// photo is unchanged afterwards and the daemon counts no handler exception.
//   - JSON bodies with invalid UTF-8 in a string or a key, an escaped lone surrogate, a
//     number out of double's range: 400 malformed_json, naming where (the byte offset);
//   - query values, form part names and paths that are not UTF-8: the message escapes
//     what it echoes (\xNN);
//   - numbers out of range in paths and queries: photo numbers beyond int are 404
//     photo_not_found, event ids beyond 2^64 or not numbers are 400 invalid_parameter.
#include <gtest/gtest.h>

#include <regex>

#include "proto/strict_json.h"
#include "server/glintd/server.h"
#include "tests/server/glintd/glintd_http_test.h"
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd {
namespace {

using namespace glint::glintd::testing;
using proto::Json;

class GlintdBadInputTest : public GlintdHttpTest<> {
 protected:
  void SetUp() override {
    SetUpDaemon("bad-input", SmallSceneJson());
    options_.auth.tokens.push_back({kAdminToken, Role::kAdmin, "admin"});
    StartServer();
    auto r = Client().Post("/api/v1/sessions", Bearer(kOperatorToken), R"({"source": "demo", "id": "s1"})",
                           "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
    // One stored photo, to check it survives everything below byte for byte.
    const CaptureRenderer renderer(SmallScene());
    const Eigen::Vector3d light = Eigen::Vector3d(0.3, 0.2, 0.9).normalized();
    photo_png_ = PngBytes(renderer.Render(light, 0).image);
    r = Client().Post(("/api/v1/sessions/s1/photos?light=" + LightParam(light)).c_str(), Bearer(kOperatorToken),
                      photo_png_, "image/png");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
  }

  // Checks an answer is the 4xx error `code` (`status` when given) with a
  // well-formed JSON body whose message is valid UTF-8; returns the message.
  std::string ExpectError(const httplib::Result& r, const std::string& code, int status, const std::string& what) {
    if (!r) {
      ADD_FAILURE() << what << ": no response";
      return "";
    }
    EXPECT_EQ(r->status, status) << what << ": " << r->body;
    EXPECT_TRUE(proto::IsValidUtf8(r->body)) << what << ": the body is not UTF-8";
    const Json j = Json::parse(r->body, nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << what << ": the body is not JSON: " << r->body;
    EXPECT_EQ(ErrorCode(r), code) << what << ": " << r->body;
    const std::string message = ErrorMessage(r);
    EXPECT_FALSE(message.empty()) << what;
    return message;
  }

  httplib::Result Send(const std::string& method, const std::string& path, const std::string& body,
                       const char* token, const std::string& type = "application/json") {
    httplib::Client c = Client();
    if (method == "POST") return c.Post(path.c_str(), Bearer(token), body, type.c_str());
    if (method == "PUT") return c.Put(path.c_str(), Bearer(token), body, type.c_str());
    if (method == "DELETE") return c.Delete(path.c_str(), Bearer(token));
    return c.Get(path.c_str(), Bearer(token));
  }

  std::string photo_png_;
};

struct JsonRoute {
  const char* method;
  const char* path;
  const char* token;
};

// Every route that reads a JSON body.
const JsonRoute kJsonRoutes[] = {
    {"POST", "/api/v1/sessions", kOperatorToken},
    {"PUT", "/api/v1/sessions/s1/camera", kOperatorToken},
    {"POST", "/api/v1/sessions/s1/capture", kOperatorToken},
    {"PUT", "/api/v1/sessions/s1/photos/0/light", kOperatorToken},
    {"PUT", "/api/v1/sessions/s1/sphere", kOperatorToken},
    {"POST", "/api/v1/sessions/s1/align", kOperatorToken},
    {"POST", "/api/v1/sessions/s1/align/adopt", kOperatorToken},
    {"POST", "/api/v1/camera/preview", kOperatorToken},
    {"PUT", "/api/v1/camera/settings", kAdminToken},
};

TEST_F(GlintdBadInputTest, InvalidUtf8InJsonBodiesIsMalformedJsonNamingTheByte) {
  const struct {
    std::string body;
    std::size_t byte;  // where the parser stops (1-based, as nlohmann counts)
    const char* what;
  } kBodies[] = {
      {"{\"name\": \"caf\xe9\"}", 15, "a Latin-1 byte in a string"},
      {"{\"na\xffme\": 1}", 5, "an invalid byte in a key"},
      {"{\"name\": \"\xc0\xaf\"}", 11, "an overlong encoding"},
      {"{\"name\": \"\xed\xa0\x80\"}", 12, "a UTF-8-encoded surrogate"},
      {"{\"name\": \"\xf4\x90\x80\x80\"}", 12, "a code point above U+10FFFF"},
      {"{\"name\": \"abc\xe2\x82\"}", 16, "a truncated sequence"},
      {"{\"name\": \"\\ud800\"}", 17, "an escaped lone surrogate"},
      {"{\"light_dir_rti\": [1e999, 0, 1]}", 0, "a number out of double's range"},
  };
  for (const auto& route : kJsonRoutes) {
    for (const auto& b : kBodies) {
      const std::string what = std::string(route.method) + " " + route.path + ", " + b.what;
      const std::string message = ExpectError(Send(route.method, route.path, b.body, route.token), "malformed_json", 400, what);
      EXPECT_NE(message.find("malformed JSON"), std::string::npos) << what << ": " << message;
      if (b.byte) EXPECT_NE(message.find("at byte " + std::to_string(b.byte)), std::string::npos) << what << ": " << message;
    }
  }
  // The raw byte is escaped in the message, not replaced.
  const std::string message =
      ExpectError(Send("POST", "/api/v1/sessions", "{\"name\": \"caf\xe9\"}", kOperatorToken), "malformed_json", 400, "e9");
  EXPECT_NE(message.find("\\xE9"), std::string::npos) << message;
  EXPECT_NE(message.find("request: "), std::string::npos) << message;
}

TEST_F(GlintdBadInputTest, InvalidUtf8InAMultipartMetaPartAndPartName) {
  httplib::MultipartFormDataItems form = {{"image", photo_png_, "p.png", "image/png"},
                                          {"meta", "{\"light_dir_rti\": [0, 0, 1], \"x\": \"\xff\"}", "", "application/json"}};
  auto r = Client().Post("/api/v1/sessions/s1/photos", Bearer(kOperatorToken), form);
  const std::string message = ExpectError(r, "malformed_json", 400, "meta part");
  EXPECT_EQ(message.rfind("meta: malformed JSON at byte", 0), 0u) << message;
  form = {{"image", photo_png_, "p.png", "image/png"}, {"ima\xffge", "x", "", "text/plain"}};
  r = Client().Post("/api/v1/sessions/s1/photos", Bearer(kOperatorToken), form);
  EXPECT_NE(ExpectError(r, "unknown_key", 400, "part name").find("\"ima\\xFFge\""), std::string::npos);
}

TEST_F(GlintdBadInputTest, NonUtf8QueryValuesAreEscapedInTheMessage) {
  const struct {
    const char* method;
    std::string path;
    const char* code;
  } kQueries[] = {
      {"GET", "/api/v1/sessions/s1/align/view.png?camera=%FFx", "invalid_parameter"},
      {"GET", "/api/v1/sessions/s1/align/pick?x=%FE%FF&y=1", "invalid_parameter"},
      {"GET", "/api/v1/sessions/s1/coverage.png?kind=cl%C3ss", "invalid_parameter"},
      {"GET", "/api/v1/sessions/s1/relight.png?light=0,0,1&intensity=%FF", "invalid_parameter"},
      {"GET", "/api/v1/sessions/s1/relight.png?light=%FF,0,1", "invalid_light_direction"},
      {"POST", "/api/v1/sessions/s1/photos?light=0,0,%E9", "invalid_light_direction"},
      {"POST", "/api/v1/sessions/s1/photos?wait=%FF&light=0,0,1", "invalid_parameter"},
      {"DELETE", "/api/v1/sessions/s1/photos/0?wait=fi%FF", "invalid_parameter"},
      {"GET", "/api/v1/sessions/s1/events?since=%FF", "invalid_parameter"},
  };
  for (const auto& q : kQueries) {
    const std::string message = ExpectError(Send(q.method, q.path, photo_png_, kOperatorToken, "image/png"), q.code,
                                            400, std::string(q.method) + " " + q.path);
    EXPECT_NE(message.find("\\x"), std::string::npos) << q.path << ": " << message;
  }
  // A long value is cut in the message.
  const std::string long_value(5000, 'a');
  const std::string message = ExpectError(
      Send("GET", "/api/v1/sessions/s1/coverage.png?kind=" + long_value, "", kViewerToken), "invalid_parameter", 400, "long");
  EXPECT_LT(message.size(), 300u) << message;
  EXPECT_NE(message.find("..."), std::string::npos) << message;
}

TEST_F(GlintdBadInputTest, NonUtf8PathsAndRoutes) {
  std::string m = ExpectError(Send("GET", "/api/v1/sessions/s%FF1", "", kViewerToken), "invalid_session_id", 400, "id");
  EXPECT_NE(m.find("\\xFF"), std::string::npos) << m;
  m = ExpectError(Send("GET", "/api/v1/nothing/%FF%FE", "", kViewerToken), "not_found", 404, "route");
  EXPECT_NE(m.find("\\xFF\\xFE"), std::string::npos) << m;
  ExpectError(Send("GET", "/api/v1/sessions/s1/%C0%AF", "", kViewerToken), "not_found", 404, "route in a session");
}

TEST_F(GlintdBadInputTest, NumbersOutOfRangeInPathsAndQueries) {
  for (const std::string number : {"2147483648", "99999999999999999999", "000000000000000000000000000000000000001x"}) {
    const std::string P = "/api/v1/sessions/s1/photos/" + number;
    if (number.back() == 'x') {  // not digits: no route
      ExpectError(Send("GET", P, "", kViewerToken), "not_found", 404, P);
      continue;
    }
    ExpectError(Send("GET", P, "", kViewerToken), "photo_not_found", 404, "GET " + P);
    ExpectError(Send("GET", P + "/image", "", kViewerToken), "photo_not_found", 404, "GET " + P + "/image");
    ExpectError(Send("DELETE", P, "", kOperatorToken), "photo_not_found", 404, "DELETE " + P);
    ExpectError(Send("PUT", P + "/light", R"({"light_dir_rti": [0, 0, 1]})", kOperatorToken), "photo_not_found", 404,
                "PUT " + P + "/light");
  }
  // Leading zeros name the same photo.
  auto r = Send("GET", "/api/v1/sessions/s1/photos/0000000000000000000000000", "", kViewerToken);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  // Event ids: beyond 2^64 - 1, negative, or not a number.
  for (const std::string since : {"18446744073709551616", "-1", "1e3", ""}) {
    const std::string P = "/api/v1/sessions/s1/events?since=" + since;
    ExpectError(Send("GET", P, "", kViewerToken), "invalid_parameter", 400, P);
  }
  httplib::Headers h = Bearer(kViewerToken);
  h.emplace("Last-Event-ID", "99999999999999999999999");
  ExpectError(Client().Get("/api/v1/sessions/s1/events", h), "invalid_parameter", 400, "Last-Event-ID");
  // JSON integers beyond int where an int is read.
  ExpectError(Send("PUT", "/api/v1/sessions/s1/sphere", R"({"photo": 99999999999999999999})", kOperatorToken),
              "invalid_input", 400, "sphere photo beyond uint64");
  ExpectError(Send("PUT", "/api/v1/sessions/s1/sphere", R"({"photo": 4294967296})", kOperatorToken), "invalid_input",
              400, "sphere photo beyond int");
  ExpectError(Send("POST", "/api/v1/sessions/s1/align", R"({"pairs": [], "photo": 18446744073709551615})",
                   kOperatorToken),
              "invalid_input", 400, "align photo at uint64 max");
}

TEST_F(GlintdBadInputTest, NothingStoredIsLostAndNoHandlerException) {
  // A burst of everything above, then the stored photo and the counters.
  for (const auto& route : kJsonRoutes) Send(route.method, route.path, "{\"\xff\": 1}", route.token);
  Send("GET", "/api/v1/sessions/s1/photos/99999999999999999999/image", "", kViewerToken);
  Send("GET", "/api/v1/sessions/s1/coverage.png?kind=%FF", "", kViewerToken);
  Send("GET", "/api/v1/%FF", "", kViewerToken);
  auto r = Client().Get("/api/v1/sessions/s1/photos/0/image", Bearer(kViewerToken));
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->body, photo_png_);
  const Json photos = JsonOf(Client().Get("/api/v1/sessions/s1/photos", Bearer(kViewerToken)));
  EXPECT_EQ(photos["photos"].size(), 1u) << photos.dump();
  r = Client().Get("/metrics", Bearer(kViewerToken));
  ASSERT_TRUE(r);
  EXPECT_NE(r->body.find("glintd_handler_exceptions_total 0\n"), std::string::npos) << r->body;
  EXPECT_NE(r->body.find("glintd_http_responses_total{code=\"5xx\"} 0\n"), std::string::npos) << r->body;
}

}  // namespace
}  // namespace glint::glintd
