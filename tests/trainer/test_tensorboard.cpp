// TensorBoard event files (apps/trainer/tensorboard.h): CRC32C and TFRecord
// framing against known vectors, and a real trainer run's tb/ read back by an
// independent reader (a bitwise CRC32C and a protobuf wire-format parser
// written here, not the writer's table or the generated code) and checked
// against days.csv, metrics.csv and summary.yaml.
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

#include "tensorboard.h"
#include "test_process.h"
#include "vvc/core/owned_files.h"

namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------------------
// The independent reader.

// CRC-32C one bit at a time (RFC 3720), no table.
std::uint32_t BitwiseCrc32c(const std::string& data) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (const char ch : data) {
    c ^= static_cast<unsigned char>(ch);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0x82F63B78u & (0u - (c & 1u)));
  }
  return ~c;
}

std::uint32_t Masked(std::uint32_t crc) {
  const std::uint32_t rotated = (crc >> 15) | (crc << 17);
  return static_cast<std::uint32_t>(rotated + 0xa282ead8u);
}

std::uint64_t LittleEndian(const std::string& s, size_t at, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i)
    v |= static_cast<std::uint64_t>(static_cast<unsigned char>(s[at + i])) << (8 * i);
  return v;
}

struct ScalarValue {
  std::string tag;
  bool has_value = false;  // field 2 present
  float value = 0.0f;
};

struct Event {
  double wall_time = 0.0;
  std::int64_t step = 0;
  bool has_file_version = false;
  std::string file_version;
  std::vector<ScalarValue> values;
};

// Protobuf wire format: a message as (field number, wire type, payload).
class Wire {
 public:
  explicit Wire(std::string bytes) : s_(std::move(bytes)) {}
  bool Done() const { return at_ >= s_.size(); }
  std::uint64_t Varint() {
    std::uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (at_ >= s_.size()) throw std::runtime_error("varint past the end");
      const auto b = static_cast<unsigned char>(s_[at_++]);
      v |= static_cast<std::uint64_t>(b & 0x7f) << shift;
      if (!(b & 0x80)) return v;
    }
    throw std::runtime_error("varint too long");
  }
  std::string Bytes(size_t n) {
    if (n > s_.size() - at_) throw std::runtime_error("field past the end");
    std::string out = s_.substr(at_, n);
    at_ += n;
    return out;
  }

 private:
  std::string s_;
  size_t at_ = 0;
};

ScalarValue ParseValue(const std::string& bytes) {
  ScalarValue v;
  Wire w(bytes);
  while (!w.Done()) {
    const std::uint64_t key = w.Varint();
    if (key == (1 << 3 | 2)) {
      v.tag = w.Bytes(w.Varint());
    } else if (key == (2 << 3 | 5)) {
      const std::string raw = w.Bytes(4);
      const auto bits = static_cast<std::uint32_t>(LittleEndian(raw, 0, 4));
      std::memcpy(&v.value, &bits, 4);
      v.has_value = true;
    } else {
      throw std::runtime_error("Summary.Value: unexpected key " + std::to_string(key));
    }
  }
  return v;
}

Event ParseEvent(const std::string& bytes) {
  Event e;
  Wire w(bytes);
  while (!w.Done()) {
    const std::uint64_t key = w.Varint();
    if (key == (1 << 3 | 1)) {
      const std::uint64_t bits = LittleEndian(w.Bytes(8), 0, 8);
      std::memcpy(&e.wall_time, &bits, 8);
    } else if (key == (2 << 3 | 0)) {
      e.step = static_cast<std::int64_t>(w.Varint());
    } else if (key == (3 << 3 | 2)) {
      e.file_version = w.Bytes(w.Varint());
      e.has_file_version = true;
    } else if (key == (5 << 3 | 2)) {
      Wire summary(w.Bytes(w.Varint()));
      while (!summary.Done()) {
        if (summary.Varint() != (1 << 3 | 2)) throw std::runtime_error("Summary: unexpected key");
        e.values.push_back(ParseValue(summary.Bytes(summary.Varint())));
      }
    } else {
      throw std::runtime_error("Event: unexpected key " + std::to_string(key));
    }
  }
  return e;
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Every record of an event file; a failed expectation for each bad CRC or
// framing error.
std::vector<Event> ReadEventFile(const std::string& path) {
  const std::string s = ReadAll(path);
  std::vector<Event> events;
  size_t at = 0;
  while (at < s.size()) {
    if (s.size() - at < 16) {
      ADD_FAILURE() << path << ": " << s.size() - at << " stray bytes at offset " << at;
      break;
    }
    const std::uint64_t length = LittleEndian(s, at, 8);
    EXPECT_EQ(LittleEndian(s, at + 8, 4), Masked(BitwiseCrc32c(s.substr(at, 8))))
        << path << ": length CRC at offset " << at;
    if (length > s.size() - at - 16) {
      ADD_FAILURE() << path << ": record at offset " << at << " runs past the end";
      break;
    }
    const std::string data = s.substr(at + 12, length);
    EXPECT_EQ(LittleEndian(s, at + 12 + length, 4), Masked(BitwiseCrc32c(data)))
        << path << ": data CRC at offset " << at;
    events.push_back(ParseEvent(data));
    at += 16 + length;
  }
  return events;
}

std::vector<std::string> EventFiles(const std::string& run_dir) {
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(run_dir + "/tb")) files.push_back(entry.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

std::string TempDir(const std::string& name) {
  const std::string dir = "/tmp/vvc_tensorboard_test_" + std::to_string(getpid()) + "_" + name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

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

// ---------------------------------------------------------------------------
// A real run.

const std::string kTrainer = std::string(VVC_BIN_DIR) + "/trainer";
const std::string kConfig = std::string(VVC_SOURCE_DIR) + "/configs/quickstart.yaml";
const std::string kCache = std::string(VVC_BIN_DIR) + "/../test-refcache";

std::vector<std::vector<std::string>> Csv(const std::string& path) {
  std::istringstream in(ReadAll(path));
  std::vector<std::vector<std::string>> rows;
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    size_t start = 0;
    for (size_t comma; (comma = line.find(',', start)) != std::string::npos; start = comma + 1)
      cells.push_back(line.substr(start, comma - start));
    cells.push_back(line.substr(start));
    rows.push_back(cells);
  }
  return rows;
}

std::int64_t SummaryInt(const std::string& run_dir, const std::string& key) {
  std::istringstream in(ReadAll(run_dir + "/summary.yaml"));
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key + ": ", 0) == 0) return std::stoll(line.substr(key.size() + 2));
  ADD_FAILURE() << "summary.yaml: no " << key;
  return -1;
}

// A run stopped after day 2 (a checkpoint), a session that "died" after
// writing events past that checkpoint (the stale records and a torn one),
// then --resume to day 4: tb/ holds every days.csv value and every round's
// loss exactly once, in files whose every record checks out.
TEST(TensorBoard, RunWritesDaysCsvAndLossesOnceAcrossAResume) {
  const std::string dir = TempDir("run");
  const std::string args = " --config " + kConfig + " -q --set algorithm.cache_dir=" + kCache +
                           " --set scenario.train_days=4 --set scenario.test_days=1"
                           " --set agent.hidden=[64,64] --set agent.initial_random_steps=96"
                           " --set run.export_policy=false --set algorithm.name=wm_sac"
                           " --set run.checkpoint_every_days=1";
  const double started = vvc::apps::UnixSeconds();
  const vvc::test::CommandRun first =
      vvc::test::RunCommand(kTrainer + args + " --out " + dir + " --set run.max_steps=192");
  ASSERT_EQ(first.exit_code, 0) << first.output;
  ASSERT_EQ(EventFiles(dir).size(), 1u);
  {
    // What a session killed after the checkpoint leaves behind (its event
    // file listed in the run's manifest, as a run lists it).
    vvc::apps::TensorBoardWriter stale(dir, [&dir](const std::string& relative) {
      vvc::core::Manifest m = *vvc::core::Manifest::Read(dir);
      m.AddFile(relative);
      m.Write(dir);
      return dir + "/" + relative;
    });
    stale.Add("day/test_reward", 2, 999.0, 1.0);
    stale.Add("update/critic_loss", 1000000, 999.0, 1.0);
    stale.Flush();
    std::ofstream(stale.path(), std::ios::app | std::ios::binary)
        << vvc::apps::TfRecord("torn").substr(0, 10);
  }
  const vvc::test::CommandRun resumed =
      vvc::test::RunCommand(kTrainer + " --resume " + dir + " -q --set run.max_steps=384");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  const double finished = vvc::apps::UnixSeconds();

  // Every record of every file, each file opening with its file_version.
  std::map<std::pair<std::string, std::int64_t>, int> seen;
  std::map<std::pair<std::string, std::int64_t>, float> value;
  const std::vector<std::string> files = EventFiles(dir);
  ASSERT_EQ(files.size(), 3u);
  for (const std::string& f : files) {
    const std::vector<Event> events = ReadEventFile(f);
    ASSERT_FALSE(events.empty()) << f;
    EXPECT_EQ(events[0].file_version, "brain.Event:2") << f;
    for (size_t i = 1; i < events.size(); ++i) {
      ASSERT_EQ(events[i].values.size(), 1u) << f << " record " << i;
      const ScalarValue& v = events[i].values[0];
      EXPECT_TRUE(v.has_value) << v.tag;
      EXPECT_GE(events[i].wall_time, started - 1.0) << v.tag;
      EXPECT_LE(events[i].wall_time, finished + 1.0) << v.tag;
      ++seen[{v.tag, events[i].step}];
      value[{v.tag, events[i].step}] = v.value;
    }
  }
  for (const auto& [key, count] : seen) EXPECT_EQ(count, 1) << key.first << " step " << key.second;

  // day/<column> at step <day> for every non-empty cell of days.csv, nothing else.
  const auto days = Csv(dir + "/days.csv");
  ASSERT_EQ(days.size(), 5u);  // header + 4 days
  size_t day_records = 0;
  for (size_t r = 1; r < days.size(); ++r) {
    const std::int64_t day = std::stoll(days[r][0]);
    EXPECT_EQ(day, static_cast<std::int64_t>(r - 1));
    for (size_t c = 1; c < days[0].size(); ++c) {
      const std::pair<std::string, std::int64_t> key{"day/" + days[0][c], day};
      if (days[r][c].empty()) {
        EXPECT_EQ(seen.count(key), 0u) << key.first << " day " << day << " is empty in days.csv";
        continue;
      }
      ++day_records;
      ASSERT_EQ(seen.count(key), 1u) << key.first << " day " << day;
      EXPECT_FLOAT_EQ(value[key], static_cast<float>(std::stod(days[r][c]))) << key.first << " day " << day;
    }
  }
  EXPECT_GE(day_records, 4u * 14u - 2u * 3u);  // days 0 and 1 may lack the learner's means
  size_t day_tags = 0, critic = 0;
  for (const auto& [key, count] : seen) {
    if (key.first.rfind("day/", 0) == 0) ++day_tags;
    if (key.first == "update/critic_loss") ++critic;
  }
  EXPECT_EQ(day_tags, day_records);

  // update/critic_loss: one record per round with updates (a metrics.csv row
  // with a critic_loss, one environment), the last at the run's update count.
  const auto metrics = Csv(dir + "/metrics.csv");
  const size_t column = std::find(metrics[0].begin(), metrics[0].end(), "critic_loss") - metrics[0].begin();
  ASSERT_LT(column, metrics[0].size());
  std::vector<float> from_csv, from_tb;
  for (size_t r = 1; r < metrics.size(); ++r)
    if (!metrics[r][column].empty()) from_csv.push_back(static_cast<float>(std::stod(metrics[r][column])));
  std::int64_t last_step = 0;
  for (const auto& [key, v] : value) {
    if (key.first != "update/critic_loss") continue;
    from_tb.push_back(v);
    last_step = key.second;
  }
  ASSERT_EQ(from_tb.size(), from_csv.size());
  ASSERT_GT(from_tb.size(), 100u);
  for (size_t i = 0; i < from_tb.size(); ++i) EXPECT_FLOAT_EQ(from_tb[i], from_csv[i]) << "round " << i;
  EXPECT_EQ(last_step, SummaryInt(dir, "updates"));
  EXPECT_EQ(critic, from_tb.size());
  EXPECT_GT(seen.count({"update/alpha", last_step}), 0u);
  EXPECT_GT(seen.count({"update/actor_loss", last_step}), 0u);

  // A new run into the directory starts tb/ afresh.
  const vvc::test::CommandRun again =
      vvc::test::RunCommand(kTrainer + args + " --out " + dir + " --overwrite --set run.max_steps=96");
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_EQ(EventFiles(dir).size(), 1u);
  fs::remove_all(dir);
}

}  // namespace
