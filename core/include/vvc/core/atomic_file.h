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

#include <string>
#include <string_view>

namespace vvc::core {

void WriteFileAtomically(const std::string& path, std::string_view contents);

// Reads a whole file; throws IoError naming the path when it cannot be read.
std::string ReadFile(const std::string& path);

}  // namespace vvc::core
