#include "proto/strict_json.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/util/error.h"

namespace glint::proto {

namespace {

// The length of the well-formed UTF-8 sequence at text[i], 0 when there is none.
std::size_t Utf8SequenceLength(std::string_view text, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char c = b(i);
  if (c < 0x80) return 1;
  std::size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // the allowed range of the second byte
  if (c >= 0xC2 && c <= 0xDF) n = 2;
  else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    if (c == 0xE0) lo = 0xA0;       // no overlongs
    else if (c == 0xED) hi = 0x9F;  // no surrogates
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    if (c == 0xF0) lo = 0x90;       // no overlongs
    else if (c == 0xF4) hi = 0x8F;  // <= U+10FFFF
  } else {
    return 0;
  }
  if (i + n > text.size()) return 0;
  if (b(i + 1) < lo || b(i + 1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if (b(i + k) < 0x80 || b(i + k) > 0xBF) return 0;
  return n;
}

// nlohmann's message without its "[json.exception.parse_error.101] " prefix.
std::string WithoutExceptionId(const std::string& what) {
  if (what.rfind("[json.exception.", 0) == 0) {
    const std::size_t end = what.find("] ");
    if (end != std::string::npos) return what.substr(end + 2);
  }
  return what;
}

}  // namespace

bool IsValidUtf8(std::string_view text) {
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = Utf8SequenceLength(text, i);
    if (n == 0) return false;
    i += n;
  }
  return true;
}

std::string EscapeForMessage(std::string_view text, std::size_t max_bytes) {
  static const char* kHex = "0123456789ABCDEF";
  std::string out;
  const std::size_t end = std::min(text.size(), max_bytes);
  for (std::size_t i = 0; i < end;) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    const std::size_t n = Utf8SequenceLength(text, i);
    if (n == 0 || c < 0x20 || c == 0x7F) {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
      ++i;
    } else if (i + n > end) {
      break;  // a sequence cut by max_bytes
    } else {
      out.append(text.substr(i, n));
      i += n;
    }
  }
  if (end < text.size()) out += "...";
  return out;
}

std::string Quoted(std::string_view value) { return "\"" + EscapeForMessage(value, 80) + "\""; }

std::string DumpJson(const Json& j, int indent) { return j.dump(indent, ' ', false, Json::error_handler_t::replace); }

Json ParseJson(const std::string& text, const std::string& what) {
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    // e.what() quotes the bytes last read, which may be anything: escaped.
    throw CodedInputError("malformed_json", what + ": malformed JSON at byte " + std::to_string(e.byte) + ": " +
                                                EscapeForMessage(WithoutExceptionId(e.what()), 400));
  } catch (const Json::exception& e) {  // out_of_range for numbers like 1e999
    throw CodedInputError("malformed_json", what + ": malformed JSON: " + EscapeForMessage(WithoutExceptionId(e.what()), 400));
  }
}

Json ReadJsonFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  GLINT_CHECK_INPUT(in, path << ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParseJson(ss.str(), path);
}

void WriteJsonFile(const std::string& path, const Json& j) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    GLINT_CHECK_INPUT(out, path << ": cannot write");
    out << DumpJson(j, 2) << "\n";
    GLINT_CHECK_INPUT(out.good(), path << ": write failed");
  }
  std::filesystem::rename(tmp, path);
}

ObjectReader::ObjectReader(const Json& j, std::string path) : j_(j), path_(std::move(path)) {
  GLINT_CHECK_INPUT(j.is_object(), path_ << ": expected a JSON object");
}

void ObjectReader::Finish() const {
  std::string unknown;
  for (auto it = j_.begin(); it != j_.end(); ++it) {
    if (!read_.count(it.key())) unknown += (unknown.empty() ? "" : ", ") + Path(it.key());
  }
  if (!unknown.empty()) throw CodedInputError("unknown_key", "unknown key(s): " + unknown);
}

bool ObjectReader::Has(const std::string& key) const { return j_.contains(key); }

const Json& ObjectReader::Raw(const std::string& key) {
  GLINT_CHECK_INPUT(j_.contains(key), Path(key) << ": required key is missing");
  read_.insert(key);
  return j_.at(key);
}

double AsNumber(const Json& j, const std::string& path) {
  GLINT_CHECK_INPUT(j.is_number(), path << ": expected a number");
  const double v = j.get<double>();
  GLINT_CHECK_INPUT(std::isfinite(v), path << ": must be finite");
  return v;
}

Eigen::Vector3d AsVec3(const Json& j, const std::string& path) {
  GLINT_CHECK_INPUT(j.is_array() && j.size() == 3, path << ": expected an array of 3 numbers");
  return Eigen::Vector3d(AsNumber(j[0], path + "[0]"), AsNumber(j[1], path + "[1]"), AsNumber(j[2], path + "[2]"));
}

double ObjectReader::Number(const std::string& key) { return AsNumber(Raw(key), Path(key)); }
double ObjectReader::Number(const std::string& key, double fallback) { return Has(key) ? Number(key) : fallback; }

int ObjectReader::Int(const std::string& key) {
  const Json& v = Raw(key);
  GLINT_CHECK_INPUT(v.is_number_integer(), Path(key) << ": expected an integer");
  // get<int>() would wrap silently (4294967297 -> 1).
  const bool in_range = v.is_number_unsigned()
                            ? v.get<uint64_t>() <= static_cast<uint64_t>(std::numeric_limits<int>::max())
                            : v.get<int64_t>() >= std::numeric_limits<int>::min() &&
                                  v.get<int64_t>() <= std::numeric_limits<int>::max();
  GLINT_CHECK_INPUT(in_range, Path(key) << ": integer out of range");
  return v.get<int>();
}
int ObjectReader::Int(const std::string& key, int fallback) { return Has(key) ? Int(key) : fallback; }

bool ObjectReader::Bool(const std::string& key, bool fallback) {
  if (!Has(key)) return fallback;
  const Json& v = Raw(key);
  GLINT_CHECK_INPUT(v.is_boolean(), Path(key) << ": expected true or false");
  return v.get<bool>();
}

std::string ObjectReader::String(const std::string& key) {
  const Json& v = Raw(key);
  GLINT_CHECK_INPUT(v.is_string(), Path(key) << ": expected a string");
  return v.get<std::string>();
}
std::string ObjectReader::String(const std::string& key, const std::string& fallback) {
  return Has(key) ? String(key) : fallback;
}

Eigen::Vector3d ObjectReader::Vec3(const std::string& key) { return AsVec3(Raw(key), Path(key)); }
Eigen::Vector3d ObjectReader::Vec3(const std::string& key, const Eigen::Vector3d& fallback) {
  return Has(key) ? Vec3(key) : fallback;
}

std::vector<double> ObjectReader::Numbers(const std::string& key) {
  const Json& v = Raw(key);
  GLINT_CHECK_INPUT(v.is_array(), Path(key) << ": expected an array of numbers");
  std::vector<double> out;
  for (std::size_t i = 0; i < v.size(); ++i) out.push_back(AsNumber(v[i], Path(key) + "[" + std::to_string(i) + "]"));
  return out;
}

}  // namespace glint::proto
