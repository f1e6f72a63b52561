// NumPy .npy files of real numbers (profiles in, profiles out).
//
// Reads format versions 1.0, 2.0 and 3.0 (3.0 differs from 2.0 only in the
// header's text encoding), dtype '<f8' or '<f4' (little-endian float64 /
// float32; float32 values are widened exactly), C order, 1-D or 2-D. Anything
// else is a core::InputError naming the file and what is wrong: bad magic,
// unsupported version or dtype, Fortran order (2-D), 0-D or 3-D and higher
// shapes, a header that does not parse, a data section shorter or longer
// than the shape says, and any NaN or infinite value (with its index).
// A file that cannot be read is a core::IoError.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace vvc::grid {

struct NpyArray {
  std::vector<std::int64_t> shape;  // one or two dimensions
  std::vector<double> data;         // C (row-major) order

  int ndim() const { return static_cast<int>(shape.size()); }
  // Rows and columns: a 1-D array of n values is n rows of one column.
  std::int64_t rows() const { return shape.empty() ? 0 : shape[0]; }
  std::int64_t cols() const { return shape.size() == 2 ? shape[1] : 1; }
  double at(std::int64_t r, std::int64_t c) const { return data[static_cast<size_t>(r * cols() + c)]; }
};

NpyArray ReadNpy(const std::string& path);
// Parses the bytes of a .npy file; `source` names it in error messages.
NpyArray ParseNpy(std::string_view bytes, const std::string& source);

// Encodes as format 1.0, dtype '<f8', C order (shape must have 1 or 2 dims
// whose product is data.size(); throws InputError otherwise).
std::string EncodeNpy(const NpyArray& array);
// Writes EncodeNpy(array) atomically (core::WriteFileAtomically).
void WriteNpy(const std::string& path, const NpyArray& array);

}  // namespace vvc::grid
