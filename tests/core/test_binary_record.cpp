// core::RecordWriter / RecordReader: the exact bytes of every type (the
// oracle is the little-endian encoding written out by hand), round trips of
// every element type, and refusal of every damaged record.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "vvc/core/binary_record.h"
#include "vvc/core/error.h"

namespace {

using vvc::core::InputError;
using vvc::core::RecordReader;
using vvc::core::RecordWriter;

std::string Hex(const std::string& bytes) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (unsigned char c : bytes) {
    if (!out.empty()) out += ' ';
    out += digits[c >> 4];
    out += digits[c & 15];
  }
  return out;
}

template <typename Write>
std::string Encode(Write write) {
  RecordWriter w;
  write(w);
  return Hex(w.bytes());
}

TEST(BinaryRecord, ScalarsHaveTheirLittleEndianBytes) {
  EXPECT_EQ(Encode([](RecordWriter& w) { w.U8(0xab); }), "ab");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.U32(0x01020304); }), "04 03 02 01");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.I32(-2); }), "fe ff ff ff");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.I32(std::numeric_limits<std::int32_t>::min()); }), "00 00 00 80");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.U64(0x0102030405060708ull); }), "08 07 06 05 04 03 02 01");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.I64(-2); }), "fe ff ff ff ff ff ff ff");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.I64(1); }), "01 00 00 00 00 00 00 00");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.F32(1.0f); }), "00 00 80 3f");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.F32(-2.0f); }), "00 00 00 c0");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.F64(1.0); }), "00 00 00 00 00 00 f0 3f");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.F64(-2.5); }), "00 00 00 00 00 00 04 c0");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.F64(-0.0); }), "00 00 00 00 00 00 00 80");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.Bool(true); }), "01");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.Bool(false); }), "00");
}

TEST(BinaryRecord, BytesAndVectorsAreCountPrefixed) {
  EXPECT_EQ(Encode([](RecordWriter& w) { w.Bytes("abc"); }), "03 00 00 00 00 00 00 00 61 62 63");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.Bytes(""); }), "00 00 00 00 00 00 00 00");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.Bytes(std::string("a\0b", 3)); }),
            "03 00 00 00 00 00 00 00 61 00 62");
  EXPECT_EQ(Encode([](RecordWriter& w) {
              w.Vector(std::vector<std::uint16_t>{1, 0x0203});
            }),
            "02 00 00 00 00 00 00 00 01 00 03 02");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.Vector(std::vector<std::int32_t>{-1}); }),
            "01 00 00 00 00 00 00 00 ff ff ff ff");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.Vector(std::vector<double>{1.0}); }),
            "01 00 00 00 00 00 00 00 00 00 00 00 00 00 f0 3f");
  EXPECT_EQ(Encode([](RecordWriter& w) { w.Vector(std::vector<float>{}); }), "00 00 00 00 00 00 00 00");
  const std::int64_t a[] = {-2, 3};
  EXPECT_EQ(Encode([&](RecordWriter& w) { w.Array(a, 2); }),
            "02 00 00 00 00 00 00 00 fe ff ff ff ff ff ff ff 03 00 00 00 00 00 00 00");
  // A sequence of calls is the concatenation of their encodings.
  EXPECT_EQ(Encode([](RecordWriter& w) {
              w.U8(1);
              w.U32(2);
              w.Bytes("z");
            }),
            "01 02 00 00 00 01 00 00 00 00 00 00 00 7a");
}

template <typename T>
std::vector<T> Extremes() {
  std::vector<T> v = {T(0), T(1), std::numeric_limits<T>::min(), std::numeric_limits<T>::max(),
                      std::numeric_limits<T>::lowest()};
  if constexpr (std::is_floating_point_v<T>) {
    v.insert(v.end(), {T(-0.0), std::numeric_limits<T>::denorm_min(), std::numeric_limits<T>::infinity(),
                       -std::numeric_limits<T>::infinity(), std::numeric_limits<T>::quiet_NaN(), T(0.1)});
  } else if constexpr (std::is_signed_v<T>) {
    v.push_back(T(-1));
  }
  return v;
}

template <typename T>
void ExpectVectorRoundTrip() {
  const std::vector<T> values = Extremes<T>();
  RecordWriter w;
  w.Vector(values);
  w.Vector(std::vector<T>{});
  EXPECT_EQ(w.bytes().size(), 8 + values.size() * sizeof(T) + 8);
  const std::string bytes = w.Take();
  RecordReader r(bytes, "vector record");
  const std::vector<T> back = r.Vector<T>();
  EXPECT_TRUE(r.Vector<T>().empty());
  r.ExpectEnd();
  ASSERT_EQ(back.size(), values.size());
  // Bit patterns (NaN != NaN, -0.0 == 0.0 would hide a difference).
  EXPECT_EQ(std::memcmp(back.data(), values.data(), values.size() * sizeof(T)), 0);
}

TEST(BinaryRecord, VectorsOfEveryElementTypeRoundTrip) {
  ExpectVectorRoundTrip<std::int8_t>();
  ExpectVectorRoundTrip<std::uint8_t>();
  ExpectVectorRoundTrip<std::int16_t>();
  ExpectVectorRoundTrip<std::uint16_t>();
  ExpectVectorRoundTrip<std::int32_t>();
  ExpectVectorRoundTrip<std::uint32_t>();
  ExpectVectorRoundTrip<std::int64_t>();
  ExpectVectorRoundTrip<std::uint64_t>();
  ExpectVectorRoundTrip<char>();
  ExpectVectorRoundTrip<float>();
  ExpectVectorRoundTrip<double>();
}

// One of every call, and the values it was made with.
std::string Mixed() {
  RecordWriter w;
  w.U8(200);
  w.U32(0xdeadbeef);
  w.I32(-7);
  w.U64(std::numeric_limits<std::uint64_t>::max());
  w.I64(std::numeric_limits<std::int64_t>::min());
  w.F32(-1.5f);
  w.F64(std::nan(""));
  w.Bool(true);
  w.Bytes("hello");
  w.Vector(std::vector<double>{2.5, -4.0});
  w.Vector(std::vector<std::int16_t>{-300});
  return w.Take();
}

void ReadMixed(RecordReader& r) {
  EXPECT_EQ(r.U8(), 200);
  EXPECT_EQ(r.U32(), 0xdeadbeefu);
  EXPECT_EQ(r.I32(), -7);
  EXPECT_EQ(r.U64(), std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(r.I64(), std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(r.F32(), -1.5f);
  EXPECT_TRUE(std::isnan(r.F64()));
  EXPECT_TRUE(r.Bool());
  EXPECT_EQ(r.Bytes(), "hello");
  EXPECT_EQ(r.Vector<double>(), (std::vector<double>{2.5, -4.0}));
  EXPECT_EQ(r.Vector<std::int16_t>(), (std::vector<std::int16_t>{-300}));
}

TEST(BinaryRecord, ScalarsRoundTripAndTheReaderTracksItsPosition) {
  const std::string bytes = Mixed();
  RecordReader r(bytes, "mixed");
  EXPECT_EQ(r.position(), 0u);
  EXPECT_EQ(r.remaining(), bytes.size());
  EXPECT_FALSE(r.AtEnd());
  ReadMixed(r);
  EXPECT_EQ(r.position(), bytes.size());
  EXPECT_EQ(r.remaining(), 0u);
  EXPECT_TRUE(r.AtEnd());
  EXPECT_NO_THROW(r.ExpectEnd());
}

TEST(BinaryRecord, TruncationAtEveryByteThrowsNamingTheRecord) {
  const std::string bytes = Mixed();
  for (size_t n = 0; n < bytes.size(); ++n) {
    const std::string cut = bytes.substr(0, n);
    RecordReader r(cut, "cut/record.bin");
    try {
      ReadMixed(r);
      ADD_FAILURE() << "a record cut to " << n << " of " << bytes.size() << " bytes was read whole";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("cut/record.bin: truncated or corrupt record", 0), 0u)
          << e.what();
    }
    EXPECT_LE(r.position(), n) << "read past the end";
  }
}

TEST(BinaryRecord, CorruptRecordsAreRefused) {
  // Trailing bytes.
  const std::string padded = Mixed() + "x";
  RecordReader r(padded, "padded");
  ReadMixed(r);
  try {
    r.ExpectEnd();
    ADD_FAILURE() << "trailing bytes accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "padded: truncated or corrupt record (1 trailing bytes)");
  }
  // A boolean of 2.
  const std::string two = "\x02";
  RecordReader b(two, "flags");
  EXPECT_THROW(b.Bool(), InputError);
  // Counts larger than the record: refused before anything is allocated.
  RecordWriter w;
  w.U64(1ull << 60);
  w.U64(0);
  const std::string huge = w.Take();
  RecordReader v(huge, "huge");
  EXPECT_THROW(v.Vector<double>(), InputError);
  RecordReader s(huge, "huge");
  EXPECT_THROW(s.Bytes(), InputError);
  // A vector one element short.
  RecordWriter sw;
  sw.U64(2);
  sw.F64(1.0);
  const std::string short_vector = sw.Take();
  RecordReader sv(short_vector, "short");
  EXPECT_THROW(sv.Vector<double>(), InputError);
  // Fail with and without a reason.
  RecordReader f("", "name");
  try {
    f.Fail("why");
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "name: truncated or corrupt record (why)");
  }
  try {
    f.Fail();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "name: truncated or corrupt record");
  }
}

TEST(BinaryRecord, TakeHandsOverTheBytes) {
  RecordWriter w;
  w.U32(5);
  EXPECT_EQ(w.bytes().size(), 4u);
  const std::string taken = w.Take();
  EXPECT_EQ(Hex(taken), "05 00 00 00");
}

}  // namespace

// Bytes written in place (BeginBytes ... EndBytes) and arrays written in
// parts (U64(n), Elements ...) give the bytes of Bytes(s) and Vector(v).
TEST(BinaryRecord, InPlaceBytesAndArraysInPartsEqualTheWholeCalls) {
  const std::vector<float> v = {1.5f, -2.0f, 3.25f, 0.0f, 7.0f};
  RecordWriter inner;
  inner.I32(-7);
  inner.Vector(v);
  RecordWriter whole;
  whole.U8(9);
  whole.Bytes(inner.bytes());
  whole.Bytes("");

  RecordWriter parts;
  parts.U8(9);
  const std::size_t at = parts.BeginBytes();
  parts.I32(-7);
  parts.U64(v.size());
  parts.Elements(v.data(), 2);
  parts.Elements(v.data() + 2, 3);
  parts.EndBytes(at);
  const std::size_t empty_at = parts.BeginBytes();
  parts.EndBytes(empty_at);
  EXPECT_EQ(parts.bytes(), whole.bytes());

  RecordReader r(parts.bytes(), "parts");
  EXPECT_EQ(r.U8(), 9);
  const std::string_view view = r.BytesView();
  EXPECT_EQ(std::string(view), inner.bytes());
  EXPECT_EQ(view.data(), parts.bytes().data() + 1 + 8);  // a view into the input, no copy
  EXPECT_EQ(r.BytesView().size(), 0u);
  EXPECT_TRUE(r.AtEnd());
}
