#pragma once
// What every fuzz target shares. A target is one parser fed arbitrary bytes: bad input
// must be an InputError (the CLI prints it, glintd answers 4xx); anything else that
// escapes (std::out_of_range, nlohmann's type_error, cv::Exception), a sanitizer report,
// a crash or a hang is a finding.
//
// Each target defines LLVMFuzzerTestOneInput. Built with -DGLINT_FUZZ=ON (clang,
// scripts/fuzz.sh) it links libFuzzer; in every other build it links replay_main.cc and
// runs over its seed corpus and kept crashers as a ctest test (fuzz.NAME.corpus).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <unistd.h>

#include "core/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace glint::fuzz {

inline std::string AsString(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// An exception other than InputError is a finding: the message, then abort (libFuzzer
// keeps the input).
[[noreturn]] inline void UnexpectedException(const char* target, const std::exception* e) {
  std::fprintf(stderr, "%s: an exception that is not an InputError escaped: %s\n", target, e ? e->what() : "(unknown)");
  std::fflush(stderr);
  std::abort();
}

// Runs fn(); InputError is the expected answer to bad input.
template <typename Fn>
void ExpectOnlyInputErrors(const char* target, Fn&& fn) {
  try {
    fn();
  } catch (const InputError&) {
  } catch (const std::exception& e) {
    UnexpectedException(target, &e);
  } catch (...) {
    UnexpectedException(target, nullptr);
  }
}

// Runs fn() on what a parser accepted (writing it and reading it back): any exception,
// an InputError too, is a finding: what the parser accepts must serialise and read back.
template <typename Fn>
void MustSucceed(const char* target, Fn&& fn) {
  try {
    fn();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: what was accepted does not write and read back: %s\n", target, e.what());
    std::fflush(stderr);
    std::abort();
  }
}

// The parsers that read a path get the input as a file: one per process, under /dev/shm
// when it exists (no disk traffic), rewritten for each input.
class ScratchFile {
 public:
  explicit ScratchFile(const std::string& ext) {
    const std::filesystem::path dir =
        std::filesystem::exists("/dev/shm") ? std::filesystem::path("/dev/shm") : std::filesystem::temp_directory_path();
    path_ = (dir / ("glint-fuzz-" + std::to_string(::getpid()) + ext)).string();
  }
  ~ScratchFile() { std::remove(path_.c_str()); }
  const std::string& Write(const uint8_t* data, size_t size) {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    return path_;
  }

 private:
  std::string path_;
};

}  // namespace glint::fuzz
