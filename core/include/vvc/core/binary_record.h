// Binary records: the one reader/writer pair behind every binary file and
// state blob of the project (checkpoints, components' SaveState, the
// reference-action cache).
//
// Encoding, independent of the host: integers and IEEE-754 floats are
// little-endian, fixed width (a float's bits are written as the unsigned
// integer of the same width); Bytes(s) is a u64 length then the bytes;
// a vector is a u64 element count then its elements. There is no framing
// beyond that: a record's layout is defined by the sequence of calls, and the
// reader must make the same sequence.
//
// The reader never reads past its input: a short or inconsistent record
// throws core::InputError "<what>: truncated or corrupt record" (with the
// reason when one is given), so a damaged file is a clear error, never
// undefined behaviour.
// Thread-safety: plain values; one thread per object.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace vvc::core {

// FNV-1a 64 of `bytes`: the checksum of the project's binary files (a change
// of any one byte always changes it). `seed` continues an earlier call's value.
inline std::uint64_t Fnv1a64(std::string_view bytes, std::uint64_t seed = 14695981039346656037ull) {
  std::uint64_t h = seed;
  for (const unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

class RecordWriter {
 public:
  void U8(std::uint8_t v) { out_.push_back(static_cast<char>(v)); }
  void U32(std::uint32_t v) { PutLe(v, 4); }
  void I32(std::int32_t v) { PutLe(static_cast<std::uint32_t>(v), 4); }
  void U64(std::uint64_t v) { PutLe(v, 8); }
  void I64(std::int64_t v) { PutLe(static_cast<std::uint64_t>(v), 8); }
  void F32(float v);
  void F64(double v);
  void Bool(bool v) { U8(v ? 1 : 0); }
  // u64 length, then the bytes.
  void Bytes(std::string_view s);
  // u64 count, then the elements. T: an integer type or float/double.
  template <typename T>
  void Vector(const std::vector<T>& v) {
    Array(v.data(), v.size());
  }
  template <typename T>
  void Array(const T* p, std::size_t n);
  // Array's elements without their count, for an array written in parts
  // (U64(n), then Elements of parts adding up to n).
  template <typename T>
  void Elements(const T* p, std::size_t n);

  // Bytes(s) written in place, for a record too large to build apart first:
  // BeginBytes writes the u64 length as a placeholder and returns where it
  // is; EndBytes(at) sets it to the number of bytes written since. The
  // result is what Bytes(s) of those bytes writes.
  std::size_t BeginBytes();
  void EndBytes(std::size_t at);
  // Capacity for n bytes in all (no reallocation, no copy, while writing them).
  void Reserve(std::size_t n) { out_.reserve(n); }
  std::size_t size() const { return out_.size(); }

  const std::string& bytes() const { return out_; }
  std::string Take() { return std::move(out_); }

 private:
  void PutLe(std::uint64_t v, int width);
  std::string out_;
};

class RecordReader {
 public:
  // `what` names the record in error messages (e.g. a file path). The bytes
  // must outlive the reader.
  RecordReader(std::string_view bytes, std::string what);

  std::uint8_t U8();
  std::uint32_t U32() { return static_cast<std::uint32_t>(GetLe(4)); }
  std::int32_t I32() { return static_cast<std::int32_t>(static_cast<std::uint32_t>(GetLe(4))); }
  std::uint64_t U64() { return GetLe(8); }
  std::int64_t I64() { return static_cast<std::int64_t>(GetLe(8)); }
  float F32();
  double F64();
  bool Bool();  // 0 or 1; anything else is corrupt
  std::string Bytes();
  // Bytes() without the copy: a view into the reader's input.
  std::string_view BytesView();
  template <typename T>
  std::vector<T> Vector();

  std::size_t position() const { return pos_; }
  std::size_t remaining() const { return data_.size() - pos_; }
  bool AtEnd() const { return pos_ == data_.size(); }
  // Throws unless every byte was read (trailing bytes mean a corrupt record).
  void ExpectEnd() const;
  [[noreturn]] void Fail(const std::string& reason = "") const;

 private:
  std::uint64_t GetLe(int width);
  const char* RawBytes(std::size_t n);  // the next n bytes (checked), consumed
  void Need(std::uint64_t n) const;
  std::string_view data_;
  std::size_t pos_ = 0;
  std::string what_;
};

// ---------------------------------------------------------------------------
// Vector/array element codecs (integers and IEEE floats only).

namespace detail {
// On a little-endian host a vector's bytes already are the encoding (one
// copy); elsewhere each element is encoded on its own. Same bytes either way.
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
constexpr bool kHostLittleEndian = true;
#else
constexpr bool kHostLittleEndian = false;
#endif
template <typename T>
constexpr bool kRecordElement = (std::is_integral_v<T> && !std::is_same_v<T, bool>) ||
                                std::is_same_v<T, float> || std::is_same_v<T, double>;
}  // namespace detail

template <typename T>
void RecordWriter::Array(const T* p, std::size_t n) {
  U64(n);
  Elements(p, n);
}

template <typename T>
void RecordWriter::Elements(const T* p, std::size_t n) {
  static_assert(detail::kRecordElement<T>, "records hold integers, float and double");
  if constexpr (detail::kHostLittleEndian) {
    out_.append(reinterpret_cast<const char*>(p), n * sizeof(T));
    return;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if constexpr (std::is_same_v<T, float>) {
      F32(p[i]);
    } else if constexpr (std::is_same_v<T, double>) {
      F64(p[i]);
    } else {
      PutLe(static_cast<std::uint64_t>(static_cast<std::make_unsigned_t<T>>(p[i])), sizeof(T));
    }
  }
}

template <typename T>
std::vector<T> RecordReader::Vector() {
  static_assert(detail::kRecordElement<T>, "records hold integers, float and double");
  const std::uint64_t n = U64();
  if (n > remaining() / sizeof(T)) Fail("a vector longer than the record");
  std::vector<T> v(static_cast<std::size_t>(n));
  if constexpr (detail::kHostLittleEndian) {
    if (n > 0) std::memcpy(v.data(), RawBytes(n * sizeof(T)), n * sizeof(T));
    return v;
  }
  for (T& x : v) {
    if constexpr (std::is_same_v<T, float>) {
      x = F32();
    } else if constexpr (std::is_same_v<T, double>) {
      x = F64();
    } else {
      x = static_cast<T>(static_cast<std::make_unsigned_t<T>>(GetLe(sizeof(T))));
    }
  }
  return v;
}

}  // namespace vvc::core
