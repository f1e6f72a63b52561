// Profiles and scenarios: built-in shapes, the noise, imports, splits.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numeric>
#include <sstream>

#include "env_test_util.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "vvc/grid/profiles.h"

namespace vvc::grid {
namespace {

using test::SharedData;
using test::TempPath;

std::vector<double> AuthorsColumn(int column) {
  std::ifstream in(SharedData("profiles/profile96_one_day.csv"));
  std::string line;
  std::getline(in, line);
  std::vector<double> out;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string cell;
    for (int c = 0; c <= column; ++c) std::getline(ss, cell, ',');
    out.push_back(std::stod(cell));
  }
  return out;
}

double Rms(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0.0;
  for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s / a.size());
}

TEST(Profiles, BuiltinShapesResembleTheAuthorsDay) {
  const std::vector<double> load = BuiltinDailyLoadShape();
  const std::vector<double> gen = BuiltinDailyGenerationShape();
  ASSERT_EQ(load.size(), 96u);
  ASSERT_EQ(gen.size(), 96u);
  const std::vector<double> authors_load = AuthorsColumn(2), authors_gen = AuthorsColumn(3);
  // A smooth fit: within 0.07 RMS of the measured day, same mean to 1e-3.
  EXPECT_LT(Rms(load, authors_load), 0.07);
  EXPECT_LT(Rms(gen, authors_gen), 0.07);
  auto mean = [](const std::vector<double>& v) {
    return std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  };
  EXPECT_NEAR(mean(load), mean(authors_load), 1e-3);
  EXPECT_NEAR(mean(gen), mean(authors_gen), 1e-3);
  // Documented landmarks.
  const auto max_load = std::max_element(load.begin(), load.end()) - load.begin();
  const auto max_gen = std::max_element(gen.begin(), gen.end()) - gen.begin();
  EXPECT_NEAR(max_load / 4.0, 10.75, 0.5);  // hour of the morning peak
  EXPECT_NEAR(max_gen / 4.0, 14.5, 0.5);
  for (double v : load) EXPECT_GT(v, 0.2);
  for (double v : gen) EXPECT_GE(v, 0.0);
}

TEST(Profiles, NoiseIsIndependentUniformPerBusAndIber) {
  const Network net = BuiltinFeeder("ieee33");
  ScenarioOptions o;
  o.num_days = 40;
  o.seed = 11;
  const Scenario s = BuiltinScenario(net, o);
  ASSERT_EQ(s.num_steps, 40 * 96);
  ASSERT_EQ(s.num_buses, 33);
  ASSERT_EQ(s.num_ibers, 3);
  const std::vector<double> load = BuiltinDailyLoadShape(), gen = BuiltinDailyGenerationShape();
  // ratio = value / shape must be U(0.8, 1.2): range, mean 1, variance 0.4^2 / 12.
  double sum = 0.0, sum2 = 0.0, lag = 0.0;
  int n = 0;
  double prev = 1.0;
  for (int t = 0; t < s.num_steps; ++t) {
    for (int i = 0; i < 33; ++i) {
      const double r = s.LoadMultiplier(t, i) / load[t % 96];
      ASSERT_GE(r, 0.8);
      ASSERT_LT(r, 1.2);
      sum += r;
      sum2 += r * r;
      lag += (r - 1.0) * (prev - 1.0);
      prev = r;
      ++n;
    }
    for (int k = 0; k < 3; ++k) {
      const double r = s.IberP(t, k) / (1.5 * gen[t % 96]);
      ASSERT_GE(r, 0.8 - 1e-12);
      ASSERT_LT(r, 1.2 + 1e-12);
    }
  }
  const double var = 0.16 / 12.0;
  EXPECT_NEAR(sum / n, 1.0, 5 * std::sqrt(var / n));
  EXPECT_NEAR(sum2 / n - (sum / n) * (sum / n), var,
              5 * var * std::sqrt(0.8 / n));          // var of (U-1)^2 is 0.8 var^2
  EXPECT_NEAR(lag / n, 0.0, 5 * var / std::sqrt(n));  // neighbouring draws uncorrelated
}

TEST(Profiles, SeedDeterminesTheScenario) {
  const Network net = BuiltinFeeder("ieee33");
  ScenarioOptions o;
  o.num_days = 3;
  o.seed = 5;
  const Scenario a = BuiltinScenario(net, o), b = BuiltinScenario(net, o);
  EXPECT_EQ(a.load_multiplier, b.load_multiplier);
  EXPECT_EQ(a.iber_p_mw, b.iber_p_mw);
  o.seed = 6;
  const Scenario c = BuiltinScenario(net, o);
  EXPECT_NE(a.load_multiplier, c.load_multiplier);
}

TEST(Profiles, NoiseFreeAndNoisyDays) {
  const Network net = BuiltinFeeder("ieee69");
  ScenarioOptions o;
  o.num_days = 4;
  o.noisy_days = 2;
  const Scenario s = BuiltinScenario(net, o);
  const std::vector<double> load = BuiltinDailyLoadShape(), gen = BuiltinDailyGenerationShape();
  bool any_noisy = false;
  for (int t = 0; t < s.num_steps; ++t) {
    const bool noisy_day = t / 96 < 2;
    for (int i = 0; i < s.num_buses; ++i) {
      if (noisy_day) {
        any_noisy = any_noisy || s.LoadMultiplier(t, i) != load[t % 96];
      } else {
        ASSERT_EQ(s.LoadMultiplier(t, i), load[t % 96]);
      }
    }
    if (!noisy_day) {
      for (int k = 0; k < s.num_ibers; ++k) ASSERT_DOUBLE_EQ(s.IberP(t, k), 1.5 * gen[t % 96]);
    }
  }
  EXPECT_TRUE(any_noisy);
}

TEST(Profiles, DayToDayVariation) {
  const Network net = BuiltinFeeder("ieee33");
  ScenarioOptions o;
  o.num_days = 365;
  o.noise_low = o.noise_high = 1.0;
  o.seasonal_load_amplitude = 0.2;
  o.seasonal_peak_day = 15;
  o.cloudiness = 0.5;
  o.seed = 3;
  const Scenario s = BuiltinScenario(net, o);
  const std::vector<double> load = BuiltinDailyLoadShape(), gen = BuiltinDailyGenerationShape();
  // Seasonal level: day 15 at 1.2, day 15 + 182 at about 0.8.
  EXPECT_NEAR(s.LoadMultiplier(15 * 96 + 40, 5) / load[40], 1.2, 1e-12);
  EXPECT_NEAR(s.LoadMultiplier((15 + 182) * 96 + 40, 5) / load[40],
              1.0 - 0.2 * std::cos(2 * M_PI * 0.5 / 365), 1e-12);
  // Cloudiness: a per-day factor in [0.5, 1], the same for every step and IB-ER of the day.
  double lo = 1.0, hi = 0.0;
  for (int d = 0; d < 365; ++d) {
    const double f = s.IberP(d * 96 + 50, 0) / (1.5 * gen[50]);
    EXPECT_NEAR(s.IberP(d * 96 + 60, 2) / (1.5 * gen[60]), f, 1e-12);
    lo = std::min(lo, f);
    hi = std::max(hi, f);
  }
  EXPECT_GE(lo, 0.5);
  EXPECT_LE(hi, 1.0);
  EXPECT_LT(lo, 0.55);
  EXPECT_GT(hi, 0.95);
}

// load_scale and pv_scale: the same scenario (same noise draws), every load
// multiplier and IB-ER power times the factor; 1 leaves it unchanged bit for bit.
TEST(Profiles, LoadAndPvScalesMultiplyTheSameScenario) {
  const Network net = BuiltinFeeder("ieee33");
  ScenarioOptions o;
  o.num_days = 2;
  o.seed = 4;
  const Scenario base = BuiltinScenario(net, o);
  o.load_scale = 0.8;
  o.pv_scale = 1.5;
  const Scenario shifted = BuiltinScenario(net, o);
  for (size_t i = 0; i < base.load_multiplier.size(); ++i)
    ASSERT_NEAR(shifted.load_multiplier[i], 0.8 * base.load_multiplier[i], 1e-15) << i;
  for (size_t i = 0; i < base.iber_p_mw.size(); ++i)
    ASSERT_NEAR(shifted.iber_p_mw[i], 1.5 * base.iber_p_mw[i], 1e-14) << i;
  o.load_scale = o.pv_scale = 1.0;
  const Scenario same = BuiltinScenario(net, o);
  EXPECT_EQ(same.load_multiplier, base.load_multiplier);
  EXPECT_EQ(same.iber_p_mw, base.iber_p_mw);
  o.pv_scale = 0.0;
  EXPECT_THROW(o.Validate(), core::InputError);
  o.pv_scale = 1.0;
  o.load_scale = 11.0;
  EXPECT_THROW(o.Validate(), core::InputError);
}

TEST(Profiles, AuthorsNpyProfilesBuildA401DayScenario) {
  const Network net = BuiltinFeeder("ieee33");
  const Profiles p =
      ReadProfilesNpy(SharedData("profiles/load96.npy"), SharedData("profiles/gen96.npy"), net);
  EXPECT_EQ(p.num_steps, 401 * 96);
  EXPECT_EQ(p.load_columns, 1);
  ScenarioOptions o;
  o.seed = 1;
  const Scenario s = BuildScenario(net, p, o);
  EXPECT_EQ(s.NumDays(), 401);
  const DaySplit split = SplitDays(s);
  EXPECT_EQ(split.train.first_day, 0);
  EXPECT_EQ(split.train.num_days, 300);
  EXPECT_EQ(split.test.first_day, 300);
  EXPECT_EQ(split.test.num_days, 101);
  EXPECT_EQ(split.test.FirstStep(), 300 * 96);
  EXPECT_EQ(split.test.EndStep(), 401 * 96);
  EXPECT_THROW(SplitDays(s, 402), core::InputError);
  EXPECT_THROW(SplitDays(s, 0), core::InputError);
  // The profile repeated to more days than it has: cyclic.
  o.num_days = 402;
  o.noise_low = o.noise_high = 1.0;
  const Scenario longer = BuildScenario(net, p, o);
  EXPECT_EQ(longer.LoadMultiplier(401 * 96 + 7, 3), p.load[7]);
}

TEST(Profiles, CsvImportMatchesNpy) {
  const Network net = BuiltinFeeder("ieee33");
  const Profiles csv =
      ReadProfilesCsv(SharedData("profiles/profile96_one_day.csv"), {"load96"}, {"gen96"}, net);
  const Profiles npy =
      ReadProfilesNpy(SharedData("profiles/load96.npy"), SharedData("profiles/gen96.npy"), net);
  ASSERT_EQ(csv.num_steps, 96);
  for (int k = 0; k < 96; ++k) {
    EXPECT_NEAR(csv.load[k], npy.load[k], 1e-9);
    EXPECT_NEAR(csv.gen[k], npy.gen[k], 1e-9);
  }
}

std::string CsvError(const std::string& name, const std::string& text,
                     const std::vector<std::string>& load_cols, const Network& net) {
  const std::string path = TempPath(name);
  core::WriteFileAtomically(path, text);
  std::string what;
  try {
    ReadProfilesCsv(path, load_cols, {"g"}, net);
    ADD_FAILURE() << name << ": no InputError";
  } catch (const core::InputError& e) {
    what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
  }
  std::remove(path.c_str());
  return what;
}

std::string DayCsv(double bad_load = 0.5, const std::string& bad_cell = "") {
  std::string s = "step,l,g\n";
  for (int k = 0; k < 96; ++k) {
    const std::string load =
        k == 10 && !bad_cell.empty() ? bad_cell : std::to_string(k == 10 ? bad_load : 0.5);
    s += std::to_string(k) + "," + load + ",0.3\n";
  }
  return s;
}

// A CSV written by a spreadsheet starts with a UTF-8 byte order mark.
TEST(Profiles, CsvWithAByteOrderMarkReads) {
  const Network net = BuiltinFeeder("ieee33");
  const std::string path = ::testing::TempDir() + "/bom.csv";
  std::string csv = "\xEF\xBB\xBFload96,gen96\n";
  for (int i = 0; i < 96; ++i) csv += "0.8,0.5\n";
  std::ofstream(path) << csv;
  const Profiles p = ReadProfilesCsv(path, {"load96"}, {"gen96"}, net);
  EXPECT_EQ(p.num_steps, 96);
}

TEST(Profiles, CsvErrorsNameTheProblem) {
  const Network net = BuiltinFeeder("ieee33");
  EXPECT_NE(CsvError("neg.csv", DayCsv(-0.1), {"l"}, net).find(":12: column 'l': negative load"),
            std::string::npos);
  EXPECT_NE(CsvError("text.csv", DayCsv(0.5, "abc"), {"l"}, net).find("'abc' is not a number"),
            std::string::npos);
  EXPECT_NE(CsvError("nan.csv", DayCsv(0.5, "nan"), {"l"}, net).find("not finite"), std::string::npos);
  EXPECT_NE(CsvError("col.csv", DayCsv(), {"nope"}, net).find("no column 'nope'"), std::string::npos);
  std::string short_day = "l,g\n0.5,0.3\n0.5,0.3\n";
  EXPECT_NE(CsvError("short.csv", short_day, {"l"}, net).find("not a positive whole number"),
            std::string::npos);
  EXPECT_NE(CsvError("empty.csv", "", {"l"}, net).find("empty CSV"), std::string::npos);
}

TEST(Profiles, ArrayShapesAndNegativeLoads) {
  const Network net = BuiltinFeeder("ieee33");
  NpyArray load, gen;
  load.shape = {96, 33};
  load.data.assign(96 * 33, 0.7);
  gen.shape = {96, 3};
  gen.data.assign(96 * 3, 0.4);
  const Profiles p = ProfilesFromArrays(load, "load.npy", gen, "gen.npy", net);
  EXPECT_EQ(p.load_columns, 33);
  EXPECT_EQ(p.gen_columns, 3);
  ScenarioOptions o;
  o.noise_low = o.noise_high = 1.0;
  const Scenario s = BuildScenario(net, p, o);
  EXPECT_EQ(s.LoadMultiplier(5, 7), 0.7);
  EXPECT_NEAR(s.IberP(5, 2), 0.6, 1e-15);

  NpyArray wrong = load;
  wrong.shape = {96 * 3, 11};
  try {
    ProfilesFromArrays(wrong, "wrong.npy", gen, "gen.npy", net);
    ADD_FAILURE();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("wrong.npy"), std::string::npos);
  }
  NpyArray negative = load;
  negative.data[5 * 33 + 4] = -0.2;
  try {
    ProfilesFromArrays(negative, "neg.npy", gen, "gen.npy", net);
    ADD_FAILURE();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("neg.npy: negative load multiplier -0.2"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("step 5, column 4"), std::string::npos) << e.what();
  }
  NpyArray odd = gen;
  odd.shape = {95, 3};
  odd.data.resize(95 * 3);
  EXPECT_THROW(ProfilesFromArrays(load, "load.npy", odd, "odd.npy", net), core::InputError);
}

TEST(Profiles, ValidateScenarioCatchesMismatches) {
  const Network net33 = BuiltinFeeder("ieee33");
  const Network net69 = BuiltinFeeder("ieee69");
  ScenarioOptions o;
  o.num_days = 1;
  Scenario s = BuiltinScenario(net33, o);
  EXPECT_NO_THROW(ValidateScenario(s, net33, "s"));
  EXPECT_THROW(ValidateScenario(s, net69, "s"), core::InputError);
  s.load_multiplier[17] = -1.0;
  EXPECT_THROW(ValidateScenario(s, net33, "s"), core::InputError);
  // A load of 1e300 (a typo) and generation of -1e6 MW, which a run met only
  // as a failed power flow or a non-finite action, are refused up front; a
  // measurement a little below zero (the paper authors' nights) is taken.
  Scenario huge = BuiltinScenario(net33, o);
  huge.load_multiplier[40] = 1e300;
  EXPECT_THROW(ValidateScenario(huge, net33, "s"), core::InputError);
  Scenario negative = BuiltinScenario(net33, o);
  negative.iber_p_mw[10] = -0.002;
  EXPECT_NO_THROW(ValidateScenario(negative, net33, "s"));
  negative.iber_p_mw[10] = -1e6;
  try {
    ValidateScenario(negative, net33, "s");
    ADD_FAILURE();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("IB-ER"), std::string::npos) << e.what();
  }
  ScenarioOptions bad;
  bad.noise_low = 0.0;
  EXPECT_THROW(bad.Validate(), core::InputError);
}

}  // namespace
}  // namespace vvc::grid
