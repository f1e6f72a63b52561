// A directory tree as a comparable value: every entry (never following a
// link) with its kind and contents, for tests that prove a command changed
// nothing outside the directory it owns.
#pragma once

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

namespace vvc::test {

// Relative path -> "dir", "link -> <target>" or "file: <contents>".
inline std::map<std::string, std::string> TreeSnapshot(const std::string& root) {
  namespace fs = std::filesystem;
  std::map<std::string, std::string> tree;
  if (!fs::exists(fs::symlink_status(root))) return tree;
  for (auto it = fs::recursive_directory_iterator(root, fs::directory_options::none);
       it != fs::recursive_directory_iterator(); ++it) {
    const std::string rel = fs::relative(it->path(), root).string();
    const fs::file_status st = it->symlink_status();
    if (fs::is_symlink(st)) {
      tree[rel] = "link -> " + fs::read_symlink(it->path()).string();
    } else if (fs::is_directory(st)) {
      tree[rel] = "dir";
    } else {
      std::ifstream in(it->path(), std::ios::binary);
      std::stringstream ss;
      ss << in.rdbuf();
      tree[rel] = "file: " + ss.str();
    }
  }
  return tree;
}

}  // namespace vvc::test
