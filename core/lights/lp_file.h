#pragma once
#include <string>
#include <vector>

#include "core/lights/lights.h"

namespace glint {

// Reads an RTI .lp file: first line N, then `photo_path x y z` per line. Photo
// paths are resolved relative to the .lp file's folder. Throws InputError naming
// the file, line and photo at fault.
std::vector<LightSpec> ReadLpFile(const std::string& path);

// Writes an .lp file; photo paths are written relative to the .lp's folder when
// they lie beneath it.
void WriteLpFile(const std::string& path, const std::vector<LightSpec>& lights);

}  // namespace glint
