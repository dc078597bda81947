#include "core/lights/lp_file.h"

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "core/util/error.h"

namespace glint {

namespace fs = std::filesystem;

std::vector<LightSpec> ReadLpFile(const std::string& path) {
  std::ifstream in(path);
  GLINT_CHECK_INPUT(in, path << ": cannot open light file");
  const fs::path dir = fs::path(path).parent_path();
  std::string line;
  int line_no = 0;
  long long n = -1;
  while (n < 0 && std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ls(line);
    GLINT_CHECK_INPUT(ls >> n && n >= 0, path << ":" << line_no << ": first line must be the photo count");
  }
  GLINT_CHECK_INPUT(n >= 0, path << ": empty light file");
  GLINT_CHECK_INPUT(n <= 1000000, path << ":" << line_no << ": photo count " << n << " is implausible");
  std::vector<LightSpec> lights;
  while (static_cast<long long>(lights.size()) < n && std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::istringstream ls(line);
    std::string photo;
    std::string xs, ys, zs;
    GLINT_CHECK_INPUT(ls >> photo >> xs >> ys >> zs,
                      path << ":" << line_no << ": expected `photo_path x y z`");
    Eigen::Vector3d d;
    try {
      std::size_t used = 0;
      d.x() = std::stod(xs, &used); if (used != xs.size()) throw std::invalid_argument(xs);
      d.y() = std::stod(ys, &used); if (used != ys.size()) throw std::invalid_argument(ys);
      d.z() = std::stod(zs, &used); if (used != zs.size()) throw std::invalid_argument(zs);
    } catch (const std::exception&) {
      GLINT_THROW_INPUT(path << ":" << line_no << ": photo " << photo << ": light direction is not three numbers");
    }
    std::ostringstream what;
    what << path << ":" << line_no << ": photo " << photo;
    LightSpec light;
    light.dir_rti = ValidateLightDir(d, what.str());
    const fs::path p(photo);
    light.photo_path = (p.is_absolute() ? p : dir / p).lexically_normal().string();
    lights.push_back(light);
  }
  GLINT_CHECK_INPUT(static_cast<long long>(lights.size()) == n,
                    path << ": header says " << n << " photos but " << lights.size() << " were listed");
  // Entries past the count would be silently dropped: report them instead.
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ls(line);
    std::string photo;
    if (ls >> photo)
      GLINT_THROW_INPUT(path << ":" << line_no << ": photo " << photo << ": listed after the header's " << n
                             << " photos (wrong count on the first line?)");
  }
  return lights;
}

void WriteLpFile(const std::string& path, const std::vector<LightSpec>& lights) {
  const fs::path dir = fs::absolute(fs::path(path)).parent_path();
  std::ofstream out(path);
  GLINT_CHECK_INPUT(out, path << ": cannot write light file");
  out << lights.size() << "\n" << std::setprecision(9);
  for (const auto& l : lights) {
    fs::path p = fs::absolute(l.photo_path).lexically_normal();
    const fs::path rel = p.lexically_relative(dir);
    const std::string shown = (!rel.empty() && rel.native().rfind("..", 0) != 0) ? rel.string() : p.string();
    out << shown << " " << l.dir_rti.x() << " " << l.dir_rti.y() << " " << l.dir_rti.z() << "\n";
  }
  GLINT_CHECK_INPUT(out.good(), path << ": write failed");
}

}  // namespace glint
