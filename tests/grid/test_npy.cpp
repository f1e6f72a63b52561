// The .npy reader on the authors' files and on corrupt files written here.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "env_test_util.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "vvc/grid/npy.h"

namespace vvc::grid {
namespace {

using test::SharedData;
using test::TempPath;

// A hand-made .npy file: magic, version, header (padded to 64), data.
std::string MakeNpy(const std::string& dict, const std::string& data, int major = 1,
                    const std::string& magic = std::string("\x93NUMPY", 6)) {
  std::string header = dict;
  const size_t prefix = magic.size() + 2 + (major == 1 ? 2 : 4);
  header.append((64 - (prefix + header.size() + 1) % 64) % 64, ' ');
  header += '\n';
  std::string out = magic;
  out += static_cast<char>(major);
  out += '\0';
  const size_t len = header.size();
  out += static_cast<char>(len & 0xff);
  out += static_cast<char>((len >> 8) & 0xff);
  if (major != 1) {
    out += static_cast<char>((len >> 16) & 0xff);
    out += static_cast<char>((len >> 24) & 0xff);
  }
  return out + header + data;
}

template <typename T>
std::string Bytes(const std::vector<T>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

// Writes `contents` to a scratch file and returns ReadNpy's error message.
std::string ErrorOf(const std::string& name, const std::string& contents) {
  const std::string path = TempPath(name);
  core::WriteFileAtomically(path, contents);
  try {
    ReadNpy(path);
  } catch (const core::InputError& e) {
    std::remove(path.c_str());
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << "message does not name the file: " << what;
    return what;
  }
  std::remove(path.c_str());
  ADD_FAILURE() << name << ": no InputError";
  return "";
}

std::vector<std::vector<double>> ReadAuthorsDay() {
  std::ifstream in(SharedData("profiles/profile96_one_day.csv"));
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::vector<double> row;
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

TEST(Npy, ReadsTheAuthorsProfiles) {
  const NpyArray load = ReadNpy(SharedData("profiles/load96.npy"));
  const NpyArray gen = ReadNpy(SharedData("profiles/gen96.npy"));
  ASSERT_EQ(load.ndim(), 1);
  EXPECT_EQ(load.rows(), 401 * 96);
  EXPECT_EQ(load.cols(), 1);
  EXPECT_EQ(gen.rows(), 401 * 96);
  // Both are one day repeated: compare with the CSV of that day.
  const auto day = ReadAuthorsDay();
  ASSERT_EQ(day.size(), 96u);
  for (int d : {0, 1, 200, 400}) {
    for (int k = 0; k < 96; ++k) {
      EXPECT_NEAR(load.data[d * 96 + k], day[k][2], 1e-9);
      EXPECT_NEAR(gen.data[d * 96 + k], day[k][3], 1e-9);
    }
  }
}

TEST(Npy, RoundTripsFloat64AndReadsFloat32AndVersion2) {
  NpyArray a;
  a.shape = {3, 2};
  a.data = {1.5, -2.0, 3.25, 0.0, 1e-300, 7.0};
  const std::string path = TempPath("roundtrip.npy");
  WriteNpy(path, a);
  const NpyArray b = ReadNpy(path);
  std::remove(path.c_str());
  EXPECT_EQ(b.shape, a.shape);
  EXPECT_EQ(b.data, a.data);
  EXPECT_EQ(b.at(2, 1), 7.0);

  const std::vector<float> f = {0.5f, 0.25f, -1.0f, 3.0f};
  const NpyArray c =
      ParseNpy(MakeNpy("{'descr': '<f4', 'fortran_order': False, 'shape': (4,), }", Bytes(f)), "f4");
  EXPECT_EQ(c.data, (std::vector<double>{0.5, 0.25, -1.0, 3.0}));
  const std::vector<double> g = {1.0, 2.0};
  const NpyArray v2 =
      ParseNpy(MakeNpy("{'descr': '<f8', 'fortran_order': False, 'shape': (1, 2), }", Bytes(g), 2), "v2");
  EXPECT_EQ(v2.rows(), 1);
  EXPECT_EQ(v2.cols(), 2);
  EXPECT_EQ(v2.data, g);
}

TEST(Npy, RejectsCorruptFiles) {
  const std::vector<double> six = {1, 2, 3, 4, 5, 6};
  const std::string good_dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (6,), }";
  // Sanity: the good file parses.
  EXPECT_EQ(ParseNpy(MakeNpy(good_dict, Bytes(six)), "good").data, six);

  EXPECT_NE(ErrorOf("magic.npy", MakeNpy(good_dict, Bytes(six), 1, "\x93NUMPX")).find("bad magic"),
            std::string::npos);
  EXPECT_NE(ErrorOf("empty.npy", "").find("bad magic"), std::string::npos);
  const std::string full = MakeNpy(good_dict, Bytes(six));
  EXPECT_NE(ErrorOf("truncated_data.npy", full.substr(0, full.size() - 5)).find("truncated"),
            std::string::npos);
  EXPECT_NE(ErrorOf("truncated_header.npy", full.substr(0, 40)).find("truncated"), std::string::npos);
  EXPECT_NE(ErrorOf("trailing.npy", full + "xyz").find("trailing"), std::string::npos);
  // A shape whose element count overflows 64 bits is caught, not wrapped.
  EXPECT_NE(
      ErrorOf("overflow.npy",
              MakeNpy("{'descr': '<f8', 'fortran_order': False, 'shape': (1099511627776, 1099511627776), }",
                      Bytes(six)))
          .find("truncated"),
      std::string::npos);
  EXPECT_NE(
      ErrorOf("int.npy", MakeNpy("{'descr': '<i8', 'fortran_order': False, 'shape': (6,), }", Bytes(six)))
          .find("dtype '<i8'"),
      std::string::npos);
  EXPECT_NE(ErrorOf("big_endian.npy",
                    MakeNpy("{'descr': '>f8', 'fortran_order': False, 'shape': (6,), }", Bytes(six)))
                .find("dtype '>f8'"),
            std::string::npos);
  std::vector<double> with_nan = six;
  with_nan[4] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(ErrorOf("nan.npy", MakeNpy(good_dict, Bytes(with_nan))).find("NaN) at [4]"), std::string::npos);
  std::vector<double> with_inf = six;
  with_inf[3] = std::numeric_limits<double>::infinity();
  EXPECT_NE(ErrorOf("inf.npy",
                    MakeNpy("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", Bytes(with_inf)))
                .find("Inf) at [1, 0]"),
            std::string::npos);
  EXPECT_NE(ErrorOf("fortran.npy",
                    MakeNpy("{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }", Bytes(six)))
                .find("Fortran"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf("3d.npy", MakeNpy("{'descr': '<f8', 'fortran_order': False, 'shape': (1, 2, 3), }", Bytes(six)))
          .find("3 dimensions"),
      std::string::npos);
  EXPECT_NE(ErrorOf("0d.npy", MakeNpy("{'descr': '<f8', 'fortran_order': False, 'shape': (), }",
                                      Bytes(std::vector<double>{1.0})))
                .find("0 dimensions"),
            std::string::npos);
  EXPECT_NE(ErrorOf("version.npy", MakeNpy(good_dict, Bytes(six), 4)).find("version 4.0"), std::string::npos);
  EXPECT_NE(
      ErrorOf("header.npy", MakeNpy("{'descr': '<f8', 'fortran_order': Maybe, 'shape': (6,), }", Bytes(six)))
          .find("True or False"),
      std::string::npos);
  EXPECT_NE(
      ErrorOf("missing_key.npy", MakeNpy("{'descr': '<f8', 'shape': (6,), }", Bytes(six))).find("lacks"),
      std::string::npos);
}

TEST(Npy, MissingFileIsIoError) { EXPECT_THROW(ReadNpy("/nonexistent/dir/x.npy"), core::IoError); }

}  // namespace
}  // namespace vvc::grid
