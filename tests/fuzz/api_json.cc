// glintd's API bodies and stored records (proto/api_json.h, proto/align_json.h), the
// text parsers of query values, and the message escaping: the first byte picks which.
// What a reader accepts must serialise and read back: a stored record that does not
// is a session that cannot be reopened.
#include <optional>

#include "proto/align_json.h"
#include "proto/api_json.h"
#include "tests/fuzz/fuzz_target.h"

namespace {

using glint::proto::Json;
using glint::proto::ParseJson;

// Parses with from(j); when it accepts, to(x) is parsed back with from.
template <typename From, typename To>
void RoundTrip(const char* name, const std::string& text, From from, To to) {
  std::optional<decltype(from(Json()))> x;
  glint::fuzz::ExpectOnlyInputErrors(name, [&] { x = from(ParseJson(text, "request")); });
  if (!x) return;
  glint::fuzz::MustSucceed(name, [&] { from(ParseJson(to(*x).dump(), "written")); });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace proto = glint::proto;
  if (size == 0) return 0;
  const std::string text = glint::fuzz::AsString(data + 1, size - 1);
  switch (data[0] % 10) {
    case 0:
      RoundTrip("create_session", text, [](const Json& j) { return proto::CreateSessionRequestFromJson(j, "request"); },
                proto::CreateSessionRequestToJson);
      break;
    case 1:
    case 2: {
      const bool require = data[0] % 10 == 2;
      RoundTrip("light_request", text,
                [require](const Json& j) { return proto::LightRequestFromJson(j, "request", require); },
                proto::LightRequestToJson);
      break;
    }
    case 3: {
      std::optional<proto::AlignRequest> req;
      glint::fuzz::ExpectOnlyInputErrors("align_request",
                                         [&] { req = proto::AlignRequestFromJson(ParseJson(text, "request"), "request"); });
      if (req)
        glint::fuzz::MustSucceed("align_request", [&] {
          proto::PairsFromJson(ParseJson(proto::PairsToJson(req->pairs).dump(), "written"), "written");
        });
      break;
    }
    case 4:
      RoundTrip("session_record", text, [](const Json& j) { return proto::SessionRecordFromJson(j, "session.json"); },
                proto::SessionRecordToJson);
      break;
    case 5:
      RoundTrip("photo_record", text, [](const Json& j) { return proto::PhotoRecordFromJson(j, "0001.json"); },
                proto::PhotoRecordToJson);
      break;
    case 6:
      RoundTrip("sphere_record", text, [](const Json& j) { return proto::SphereRecordFromJson(j, "sphere.json"); },
                proto::SphereRecordToJson);
      break;
    case 7:
      glint::fuzz::ExpectOnlyInputErrors("light_text", [&] {
        const Eigen::Vector3d d = proto::ParseLightDirText(text, "light");
        GLINT_CHECK(d.allFinite() && std::abs(d.norm() - 1) < 1e-9 && d.z() >= 0, "an invalid direction accepted");
      });
      break;
    case 8:
      if (proto::IsValidSessionId(text))  // always one safe directory name
        GLINT_CHECK(!text.empty() && text.size() <= 64 && text != "." && text != ".." &&
                        text.find_first_of("/\\.\0", 0, 4) == std::string::npos,
                    "an unsafe session id accepted");
      break;
    case 9: {  // what error messages echo: always UTF-8, always serialisable, bounded
      const std::string q = proto::Quoted(text);
      GLINT_CHECK(proto::IsValidUtf8(q) && q.size() <= 2 + 4 * 80 + 3, "Quoted: not UTF-8 or unbounded");
      GLINT_CHECK(proto::IsValidUtf8(proto::EscapeForMessage(text, size)));
      proto::DumpJson(Json{{"message", text}});
      Json{{"message", q}}.dump();  // throws (a finding) if q is not UTF-8
      break;
    }
  }
  return 0;
}
