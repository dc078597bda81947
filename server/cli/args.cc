#include "server/cli/args.h"

#include "core/util/error.h"

namespace glint::cli {

Args::Args(const std::vector<std::string>& argv, const std::set<std::string>& valued,
           const std::set<std::string>& switches, int positional) {
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a.rfind("--", 0) == 0) {
      const std::string name = a.substr(2);
      if (valued.count(name)) {
        GLINT_CHECK_INPUT(i + 1 < argv.size(), a << " needs a value");
        GLINT_CHECK_INPUT(!values_.count(name), a << " given twice");
        values_[name] = argv[++i];
      } else if (switches.count(name)) {
        switches_.insert(name);
      } else {
        GLINT_THROW_INPUT("unknown option " << a);
      }
    } else {
      GLINT_CHECK_INPUT(static_cast<int>(positional_.size()) < positional, "unexpected argument '" << a << "'");
      positional_.push_back(a);
    }
  }
}

bool Args::Has(const std::string& flag) const { return values_.count(flag) || switches_.count(flag); }

std::string Args::Get(const std::string& flag) const {
  auto it = values_.find(flag);
  GLINT_CHECK_INPUT(it != values_.end(), "--" << flag << " is required");
  return it->second;
}

std::string Args::Get(const std::string& flag, const std::string& fallback) const {
  auto it = values_.find(flag);
  return it == values_.end() ? fallback : it->second;
}

int Args::GetInt(const std::string& flag, int fallback) const {
  auto it = values_.find(flag);
  if (it == values_.end()) return fallback;
  try {
    std::size_t used = 0;
    const int v = std::stoi(it->second, &used);
    if (used == it->second.size()) return v;
  } catch (const std::exception&) {
  }
  GLINT_THROW_INPUT("--" << flag << ": expected an integer, got '" << it->second << "'");
}

double Args::GetDouble(const std::string& flag, double fallback) const {
  auto it = values_.find(flag);
  if (it == values_.end()) return fallback;
  try {
    std::size_t used = 0;
    const double v = std::stod(it->second, &used);
    if (used == it->second.size()) return v;
  } catch (const std::exception&) {
  }
  GLINT_THROW_INPUT("--" << flag << ": expected a number, got '" << it->second << "'");
}

}  // namespace glint::cli
