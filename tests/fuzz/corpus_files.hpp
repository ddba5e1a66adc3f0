// The files of a fuzz corpus or regression folder, for the Catch tests that
// replay them (tests/test_qp_trust.cpp, tests/test_planner_fuzz_replay.cpp).
#pragma once

#include <dirent.h>

#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

namespace fuzzing {

/// (path, bytes) of every file in `dir` (not hidden ones); none if it is missing.
inline std::vector<std::pair<std::string, std::vector<char>>> readFolder(const std::string& dir) {
  std::vector<std::pair<std::string, std::vector<char>>> files;
  DIR* d = opendir(dir.c_str());
  if (d == nullptr) return files;
  while (const dirent* entry = readdir(d)) {
    if (entry->d_name[0] == '.') continue;
    const std::string path = dir + "/" + entry->d_name;
    std::ifstream in(path, std::ios::binary);
    files.emplace_back(path, std::vector<char>((std::istreambuf_iterator<char>(in)),
                                               std::istreambuf_iterator<char>()));
  }
  closedir(d);
  return files;
}

}  // namespace fuzzing
