// TensorBoard event files (apps/common/tensorboard.h): CRC32C and TFRecord
// framing against known vectors, the writer and DropEvents, read back by an
// independent reader (tb_reader.h).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "tb_reader.h"
#include "tensorboard.h"

namespace {

using namespace vvc::test::tb;  // NOLINT: the test's own reader

// ---------------------------------------------------------------------------
// CRC32C and framing.

TEST(Crc32c, KnownVectors) {
  EXPECT_EQ(vvc::apps::Crc32c(""), 0u);
  EXPECT_EQ(vvc::apps::Crc32c("123456789"), 0xE3069283u);
  // RFC 3720, B.4.
  EXPECT_EQ(vvc::apps::Crc32c(std::string(32, '\0')), 0x8A9136AAu);
  EXPECT_EQ(vvc::apps::Crc32c(std::string(32, '\xff')), 0x62A8AB43u);
  std::string ascending, descending;
  for (int i = 0; i < 32; ++i) ascending += static_cast<char>(i), descending += static_cast<char>(31 - i);
  EXPECT_EQ(vvc::apps::Crc32c(ascending), 0x46DD794Eu);
  EXPECT_EQ(vvc::apps::Crc32c(descending), 0x113FDB5Cu);
  EXPECT_EQ(BitwiseCrc32c("123456789"), 0xE3069283u);  // the reader's own CRC too
}

TEST(Crc32c, TableEqualsBitwiseOnRandomData) {
  std::mt19937 rng(7);
  for (int n = 0; n < 300; ++n) {
    std::string s(n, '\0');
    for (char& c : s) c = static_cast<char>(rng());
    ASSERT_EQ(vvc::apps::Crc32c(s), BitwiseCrc32c(s)) << "length " << n;
  }
}

TEST(Crc32c, Mask) {
  EXPECT_EQ(vvc::apps::MaskCrc(0), 0xa282ead8u);
  // 0xE3069283 rotated right by 15 is 0x2507C60D; plus the delta (mod 2^32).
  EXPECT_EQ(vvc::apps::MaskCrc(0xE3069283u), 0xC78AB0E5u);
}

TEST(TensorBoardRecord, Framing) {
  const std::string data("ab\0c", 4);
  const std::string r = vvc::apps::TfRecord(data);
  ASSERT_EQ(r.size(), 8u + 4u + 4u + 4u);
  EXPECT_EQ(r.substr(0, 8), std::string("\x04\0\0\0\0\0\0\0", 8));
  EXPECT_EQ(LittleEndian(r, 8, 4), Masked(BitwiseCrc32c(r.substr(0, 8))));
  EXPECT_EQ(r.substr(12, 4), data);
  EXPECT_EQ(LittleEndian(r, 16, 4), Masked(BitwiseCrc32c(data)));
}

// ---------------------------------------------------------------------------
// The writer and DropEvents.

TEST(TensorBoard, WriterRoundTrip) {
  const std::string dir = TempDir("writer");
  {
    vvc::apps::TensorBoardWriter w(dir);
    EXPECT_EQ(fs::path(w.path()).parent_path(), fs::path(dir + "/tb"));
    EXPECT_EQ(fs::path(w.path()).filename().string().rfind("events.out.tfevents.", 0), 0u);
    w.Add("a/zero", 0, 0.0, 12.5);
    w.Add("b", 7, -1.25, 13.0);
    w.Add("c", 1LL << 40, 1e-3, 14.0);
    w.Flush();
    vvc::apps::TensorBoardWriter second(dir);  // same second: a name of its own
    EXPECT_NE(second.path(), w.path());
  }
  const std::vector<std::string> files = EventFiles(dir);
  ASSERT_EQ(files.size(), 2u);
  const std::vector<Event> e = ReadEventFile(files[0]);
  ASSERT_EQ(e.size(), 4u);
  EXPECT_TRUE(e[0].has_file_version);
  EXPECT_EQ(e[0].file_version, "brain.Event:2");
  EXPECT_GT(e[0].wall_time, 1.7e9);
  ASSERT_EQ(e[1].values.size(), 1u);
  EXPECT_EQ(e[1].values[0].tag, "a/zero");
  EXPECT_TRUE(e[1].values[0].has_value);  // a zero is written: TensorBoard needs the field
  EXPECT_EQ(e[1].values[0].value, 0.0f);
  EXPECT_EQ(e[1].step, 0);
  EXPECT_EQ(e[1].wall_time, 12.5);
  ASSERT_EQ(e[2].values.size(), 1u);
  EXPECT_EQ(e[2].values[0].tag, "b");
  EXPECT_EQ(e[2].values[0].value, -1.25f);
  EXPECT_EQ(e[2].step, 7);
  EXPECT_EQ(e[3].step, 1LL << 40);
  EXPECT_EQ(e[3].values[0].value, 1e-3f);
  EXPECT_EQ(ReadEventFile(files[1]).size(), 1u);
  fs::remove_all(dir);
}

TEST(TensorBoard, DropEventsKeepsWhatIsAskedAndCutsATornRecord) {
  const std::string dir = TempDir("drop");
  std::string path;
  {
    vvc::apps::TensorBoardWriter w(dir);
    path = w.path();
    for (int step = 0; step < 6; ++step) w.Add(step % 2 ? "odd" : "even", step, step, 1.0);
  }
  const std::string torn = vvc::apps::TfRecord("some event").substr(0, 13);
  std::ofstream(path, std::ios::app | std::ios::binary) << torn;
  std::ofstream(path + ".tmp.123") << "left by a kill";
  vvc::apps::DropEvents(
      dir, [](const std::string& tag, std::int64_t step) { return tag == "even" ? step < 4 : step < 2; });
  EXPECT_FALSE(fs::exists(path + ".tmp.123"));
  const std::vector<Event> e = ReadEventFile(path);
  ASSERT_EQ(e.size(), 4u);  // file_version, even 0, odd 1, even 2
  EXPECT_TRUE(e[0].has_file_version);
  EXPECT_EQ(e[1].step, 0);
  EXPECT_EQ(e[2].step, 1);
  EXPECT_EQ(e[3].step, 2);
  fs::remove_all(dir);
}

// One flipped byte lost every later record of a file on --resume (246 -> 3):
// now only the record it is in goes, and the repair is reported.
TEST(TensorBoard, ADamagedRecordLosesItselfOnly) {
  for (const int where : {0, 1, 2}) {  // in a record's length, its header CRC, its data
    const std::string dir = TempDir("flip" + std::to_string(where));
    std::string path;
    {
      vvc::apps::TensorBoardWriter w(dir);
      path = w.path();
      for (int step = 0; step < 50; ++step) w.Add("x", step, step, 1.0);
    }
    std::string bytes = ReadAll(path);
    const std::vector<Event> before = ReadEventFile(path);
    ASSERT_EQ(before.size(), 51u);
    // The 20th record starts at the sum of the lengths before it.
    size_t at = 0;
    for (int r = 0; r < 20; ++r) at += 16 + static_cast<size_t>(LittleEndian(bytes, at, 8));
    const size_t offset = where == 0 ? at + 1 : where == 1 ? at + 9 : at + 14;
    bytes[offset] = static_cast<char>(bytes[offset] ^ 0x10);
    std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
    const std::vector<std::string> repairs =
        vvc::apps::DropEvents(dir, [](const std::string&, std::int64_t) { return true; });
    ASSERT_EQ(repairs.size(), 1u);
    EXPECT_NE(repairs[0].find("damaged"), std::string::npos) << repairs[0];
    const std::vector<Event> after = ReadEventFile(path);
    EXPECT_EQ(after.size(), 50u) << "where " << where;  // every record but the damaged one
    EXPECT_EQ(after.back().step, 49);
    fs::remove_all(dir);
  }
}

}  // namespace
