// The replay driver: runs a fuzz harness's LLVMFuzzerTestOneInput on files, without libFuzzer,
// so any build (gcc, release, the sanitize preset) replays the seeds and the regression inputs
// (ctest fuzz.replay.*). Prints each file's outcome; a bug aborts, as under the fuzzer.
// Inputs after --refused (the regression inputs) must also be refused, with one of our errors.
//   usage: fuzz_replay_NAME FILE_OR_FOLDER... [--refused FILE_OR_FOLDER...]
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);
extern "C" __attribute__((weak)) int LLVMFuzzerInitialize(int* argc, char*** argv);

int main(int argc, char** argv) {
  if (LLVMFuzzerInitialize != nullptr) LLVMFuzzerInitialize(&argc, &argv);
  std::vector<std::pair<std::filesystem::path, bool>> files;  // (file, must be refused)
  bool refused_part = false;
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path arg(argv[i]);
    if (arg == "--refused") {
      refused_part = true;
    } else if (std::filesystem::is_directory(arg)) {
      std::vector<std::filesystem::path> in_folder;
      for (const auto& entry : std::filesystem::directory_iterator(arg))
        if (entry.is_regular_file()) in_folder.push_back(entry.path());
      std::sort(in_folder.begin(), in_folder.end());
      for (const auto& f : in_folder) files.emplace_back(f, refused_part);
    } else {
      files.emplace_back(arg, refused_part);
    }
  }
  if (files.empty()) {
    std::fprintf(stderr, "%s: no input files\n", argv[0]);
    return 2;
  }
  int wrongly_accepted = 0;
  for (const auto& [file, must_refuse] : files) {
    std::ifstream in(file, std::ios::binary);
    const std::vector<char> bytes{std::istreambuf_iterator<char>(in), {}};
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    const std::string& outcome = dilatancy::fuzz::last_outcome();
    const bool accepted = outcome.rfind("accepted", 0) == 0;
    if (must_refuse && accepted) ++wrongly_accepted;
    std::printf("%s: %s%s\n", file.filename().c_str(), outcome.substr(0, 200).c_str(),
                must_refuse && accepted ? "  <-- FAIL: a regression input must be refused" : "");
  }
  std::printf("%zu inputs replayed, no crash; %d regression input(s) wrongly accepted\n",
              files.size(), wrongly_accepted);
  return wrongly_accepted == 0 ? 0 : 1;
}
