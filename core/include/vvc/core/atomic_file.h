// Atomic file output: results and checkpoints are never half-written.
//
// WriteFileAtomically writes to "<path>.tmp.<pid>" in the same directory,
// flushes it to disk (fsync), then renames it over <path>. A reader sees either
// the old file or the whole new one. The temporary file is created anew
// (O_EXCL) and never through a symbolic link; the rename replaces a link at
// <path> by the file rather than writing its target. On any failure (unwritable directory, disk
// full) the temporary file is removed, <path> is left untouched and IoError is
// thrown with the path and the system's reason.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace vvc::core {

void WriteFileAtomically(const std::string& path, std::string_view contents);

// Reads a whole file; throws IoError naming the path when it cannot be read.
std::string ReadFile(const std::string& path);

// The documented limits of what vvc reads from users (docs/RUN_DIRECTORY.md).
inline constexpr std::uint64_t kMaxConfigBytes = 16ull << 20;  // YAML configurations, sweep specs
inline constexpr std::uint64_t kMaxCaseBytes = 256ull << 20;   // MATPOWER case files
inline constexpr std::uint64_t kMaxProfileBytes = 4ull << 30;  // load and generation profiles
inline constexpr std::uint64_t kMaxPolicyBytes = 4ull << 30;   // exported policies
inline constexpr std::uint64_t kMaxStateBytes = 256ull << 30;  // checkpoints (vvc's own)

// Reads a whole input file: a regular file (a FIFO, a device such as
// /dev/zero or a directory is refused without blocking or reading it) of at
// most `max_bytes`. InputError naming the path, `what` it is and the limit
// otherwise; IoError when it cannot be read.
std::string ReadInputFile(const std::string& path, std::uint64_t max_bytes, const std::string& what);
// The same checks without reading it (for a reader of its own: LibTorch's).
void CheckInputFile(const std::string& path, std::uint64_t max_bytes, const std::string& what);

}  // namespace vvc::core
