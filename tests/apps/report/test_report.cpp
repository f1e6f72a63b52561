// The report script (apps/report/report.py, installed as ${VVC_BIN_DIR}/report)
// on synthetic run directories: the figures are valid PNG files and every
// number of summary.md matches final-window means computed here from the
// same synthetic days.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <map>
#include <optional>

#include "apps_test_util.h"

namespace vvc::apps {
namespace {

namespace fs = std::filesystem;
using testing::Lines;
using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

const std::string kReport = std::string(VVC_BIN_DIR) + "/report";
constexpr int kFinal = 50;

// One synthetic run: daily values are closed-form functions of the day.
struct SyntheticRun {
  std::string name, algorithm, feeder = "ieee33";
  double lambda = 0.0;
  int seed = 0;
  int days = 60;
  double train0 = 0, test0 = 0, loss0 = 0, viol0 = 0, critic0 = 0;
  double ramp = 0;  // testing reward per day
  bool learner = true;

  double Train(int d) const { return train0 + 0.1 * std::sin(d) + 0.3 * seed; }
  double Test(int d) const { return test0 + ramp * d + 0.05 * std::cos(d) - 0.2 * seed; }
  double Loss(int d) const { return loss0 + 0.01 * d + 0.02 * seed; }
  double Viol(int d) const { return d % 4 == 0 ? viol0 : 0.0; }
  double Critic(int d) const { return learner ? critic0 / (1.0 + d) : NAN; }
  double TestVmax(int d) const { return 1.04 + 0.05 * Viol(d); }  // above 1.05 on violating days

  // Mean of f over the first n days.
  double First(const std::function<double(int)>& f, int n) const {
    double s = 0;
    for (int d = 0; d < n; ++d) s += f(d);
    return s / n;
  }

  // Mean of f over the final window of days.
  double Final(const std::function<double(int)>& f) const {
    double s = 0;
    int n = 0;
    for (int d = std::max(0, days - kFinal); d < days; ++d) s += f(d), ++n;
    return s / n;
  }
  double FinalTrain() const {
    return Final([this](int d) { return Train(d); });
  }
  double FinalTest() const {
    return Final([this](int d) { return Test(d); });
  }
  double FinalLoss() const {
    return Final([this](int d) { return Loss(d); });
  }
  double FinalViolPercent() const {
    return 100.0 * Final([this](int d) { return Viol(d); });
  }
  double FinalCritic() const {
    return Final([this](int d) { return Critic(d); });
  }

  void Write(const std::string& dir) const {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "# Resolved configuration\nrun:\n  name: \"%s\"\n  seed: %d\nnetwork:\n  feeder: %s\n"
                  "algorithm:\n  name: %s\n  lambda: %.17g\n",
                  name.c_str(), seed, feeder.c_str(), algorithm.c_str(), lambda);
    WriteText(dir + "/config.yaml", buf);
    WriteText(dir + "/status.txt", "done\n");
    std::string csv =
        "day,train_reward,test_reward,loss_mw,test_loss_mw,violation_rate,test_violation_rate,vmin,vmax,"
        "test_vmin,test_vmax,critic_loss,actor_loss,alpha,pf_failures\n";
    for (int d = 0; d < days; ++d) {
      std::string critic = "";
      if (learner) {
        std::snprintf(buf, sizeof buf, "%.9g", Critic(d));
        critic = buf;
      }
      std::snprintf(buf, sizeof buf, "%d,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,0.96,1.04,0.96,%.9g,%s,,,0\n", d,
                    Train(d), Test(d), Loss(d) + 0.5, Loss(d), Viol(d), Viol(d), TestVmax(d), critic.c_str());
      csv += buf;
    }
    WriteText(dir + "/days.csv", csv);
  }
};

// "12.5" or "12.5 [11, 14]" -> (mean, min, max); nullopt for "–".
struct Cell {
  double mean, lo, hi;
};
std::optional<Cell> ParseCell(const std::string& text) {
  if (text.find_first_of("0123456789") == std::string::npos) return std::nullopt;
  Cell c{};
  c.mean = std::stod(text);
  c.lo = c.hi = c.mean;
  const size_t open = text.find('[');
  if (open != std::string::npos) {
    c.lo = std::stod(text.substr(open + 1));
    c.hi = std::stod(text.substr(text.find(',', open) + 1));
  }
  return c;
}

// The cells of the markdown table row whose first cell is `first`, in the
// section that starts with the heading line beginning with `section`.
std::vector<std::string> Row(const std::string& md, const std::string& section, const std::string& first) {
  bool in_section = false;
  for (const std::string& line : Lines(md)) {
    if (line.rfind("#", 0) == 0) in_section = line.rfind(section, 0) == 0;
    if (!in_section || line.rfind("| ", 0) != 0) continue;
    std::vector<std::string> cells;
    size_t pos = 1;
    while (pos < line.size()) {
      const size_t next = line.find('|', pos);
      if (next == std::string::npos) break;
      std::string cell = line.substr(pos, next - pos);
      cell.erase(0, cell.find_first_not_of(' '));
      cell.erase(cell.find_last_not_of(' ') + 1);
      cells.push_back(cell);
      pos = next + 1;
    }
    if (!cells.empty() && cells[0] == first) return cells;
  }
  ADD_FAILURE() << "no row '" << first << "' in section '" << section << "'";
  return {};
}

// summary.md prints 6 significant digits.
void ExpectNear6(double expected, const std::string& cell, const std::string& what) {
  const auto c = ParseCell(cell);
  ASSERT_TRUE(c.has_value()) << what << ": '" << cell << "'";
  EXPECT_NEAR(c->mean, expected, 1e-5 * std::max(1.0, std::abs(expected))) << what << ": '" << cell << "'";
}
void ExpectSpread(const std::vector<double>& values, const std::string& cell, const std::string& what) {
  double sum = 0, lo = values[0], hi = values[0];
  for (double v : values) sum += v, lo = std::min(lo, v), hi = std::max(hi, v);
  const auto c = ParseCell(cell);
  ASSERT_TRUE(c.has_value()) << what << ": '" << cell << "'";
  const double tol = 1e-5 * std::max(1.0, std::abs(sum / values.size()));
  EXPECT_NEAR(c->mean, sum / values.size(), tol) << what;
  EXPECT_NEAR(c->lo, lo, tol) << what;
  EXPECT_NEAR(c->hi, hi, tol) << what;
}

// A PNG: signature, an IHDR of at least min_w x min_h pixels, and IEND.
void ExpectPng(const std::string& path, std::uint32_t min_w, std::uint32_t min_h) {
  const std::string bytes = ReadText(path);
  ASSERT_GT(bytes.size(), 33u) << path;
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << path;
  EXPECT_EQ(bytes.substr(12, 4), "IHDR") << path;
  auto be32 = [&](size_t at) {
    std::uint32_t v = 0;
    for (size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(bytes[at + i]);
    return v;
  };
  EXPECT_GE(be32(16), min_w) << path;
  EXPECT_GE(be32(20), min_h) << path;
  EXPECT_EQ(bytes.substr(bytes.size() - 8, 4), "IEND") << path;
}

class ReportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kReport)) GTEST_FAIL() << kReport << " missing: build the `report` target";
    auto add = [&](std::string name, std::string algorithm, double lambda, int seed, double train0,
                   double test0, double loss0, double viol0, double critic0, bool learner = true,
                   int days = 60) {
      SyntheticRun r;
      r.name = name;
      r.algorithm = algorithm;
      r.lambda = lambda;
      r.seed = seed;
      r.train0 = train0;
      r.test0 = test0;
      r.loss0 = loss0;
      r.viol0 = viol0;
      r.critic0 = critic0;
      r.learner = learner;
      r.days = days;
      runs_[name] = r;
    };
    add("mbo", "mbo", 0.3, 0, -10, -10, 10, 0.0, 0, false);
    add("wmbo", "wmbo", 0.3, 0, -12, -12, 11.5, 0.02, 0, false);
    add("sac-seed0", "sac", 0.3, 0, -20, -18, 14, 0.3, 5);
    add("sac-seed1", "sac", 0.3, 1, -21, -19, 15, 0.2, 6);
    runs_["sac-seed0"].ramp = runs_["sac-seed1"].ramp = 0.15;                // they pass WMBO (-12) mid-run
    add("wm_sac_w", "wm_sac_w", 0.3, 0, -19, -17, 13.5, 0.25, 4, true, 30);  // shorter than the window
    const double lambdas[] = {0.2, 0.4, 0.8};
    const double test0[] = {-11.5, -10.5, -13};  // lambda 0.4 is the best
    for (int i = 0; i < 3; ++i) {
      for (int seed = 0; seed < 2; ++seed) {
        char name[64];
        std::snprintf(name, sizeof name, "wm_sac-lambda%g-seed%d", lambdas[i], seed);
        add(name, "wm_sac", lambdas[i], seed, test0[i] + 0.5, test0[i], 10.2 + i, 0.01 * i, 1 + i);
      }
    }
    // Half the runs in a sweep directory with an index, the rest loose.
    std::string index = "trial,status,run_dir,lambda,seed\n";
    for (const auto& [name, r] : runs_) {
      if (r.algorithm == "wm_sac") {
        r.Write(dir_ / ("sweep/trials/" + name));
        index += name + ",done,trials/" + name + ",0,0\n";
      } else {
        r.Write(dir_ / ("runs/" + name));
      }
    }
    WriteText(dir_ / "sweep/index.csv", index);
    // A trial listed but never started is ignored.
    WriteText(dir_ / "sweep/index.csv", index + "never,pending,trials/never,1,0\n");
  }
  // % of the WMBO -> MBO gap in final testing reward that `reward` closes.
  double GapClosed(double reward) const {
    const double mbo = runs_.at("mbo").FinalTest(), wmbo = runs_.at("wmbo").FinalTest();
    return 100.0 * (reward - wmbo) / (mbo - wmbo);
  }
  int Report(const std::string& extra = "") {
    const std::string cmd = kReport + " " + (dir_ / "sweep") + " " + (dir_ / "runs") + " --out " +
                            (dir_ / "out") + " " + extra + " > " + (dir_ / "report.log") + " 2>&1";
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  TempDir dir_;
  std::map<std::string, SyntheticRun> runs_;
};

TEST_F(ReportTest, FiguresArePngs) {
  ASSERT_EQ(Report(), 0) << ReadText(dir_ / "report.log");
  for (const char* f :
       {"comparison_ieee33.png", "lambda_ieee33.png", "lambda_days_ieee33.png", "error_ieee33.png"}) {
    ExpectPng(dir_ / ("out/" + std::string(f)), 1000, 400);
  }
}

// status.txt "running" with nobody holding the run's lock (.lock, see
// core/dir_lock.h) is a run that was killed: the report says interrupted.
TEST_F(ReportTest, StaleRunningStatusIsReportedInterrupted) {
  WriteText(dir_ / "runs/sac-seed0/status.txt", "running\n");
  WriteText(dir_ / "runs/sac-seed1/status.txt", "running\n");
  const std::string held = dir_ / "runs/sac-seed1/.lock";
  WriteText(held, "1\n");
  const int fd = ::open(held.c_str(), O_RDWR);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);  // as a live trainer holds it
  ASSERT_EQ(Report(), 0) << ReadText(dir_ / "report.log");
  ::close(fd);
  const std::string md = ReadText(dir_ / "out/summary.md");
  const auto stale = Row(md, "### Runs", "sac-seed0"), live = Row(md, "### Runs", "sac-seed1");
  ASSERT_GE(stale.size(), 5u);
  ASSERT_GE(live.size(), 5u);
  EXPECT_EQ(stale[4], "interrupted");
  EXPECT_EQ(live[4], "running");
}

TEST_F(ReportTest, SummaryNumbersMatchTheFinalWindowMeans) {
  ASSERT_EQ(Report(), 0) << ReadText(dir_ / "report.log");
  const std::string md = ReadText(dir_ / "out/summary.md");

  // Runs table: final days, training/testing reward, gap, critic loss, loss, violation rate.
  for (const auto& [name, r] : runs_) {
    const auto cells = Row(md, "### Runs", name);
    ASSERT_EQ(cells.size(), 13u) << name;
    EXPECT_EQ(cells[3], std::to_string(r.seed)) << name;
    EXPECT_EQ(cells[5], std::to_string(r.days)) << name;
    EXPECT_EQ(cells[6], std::to_string(std::min(r.days, kFinal))) << name;
    ExpectNear6(r.FinalTrain(), cells[7], name + " training reward");
    ExpectNear6(r.FinalTest(), cells[8], name + " testing reward");
    ExpectNear6(r.FinalTrain() - r.FinalTest(), cells[9], name + " gap");
    if (r.learner) {
      ExpectNear6(r.FinalCritic(), cells[10], name + " critic loss");
    } else {
      EXPECT_EQ(cells[10], "–") << name;
    }
    ExpectNear6(r.FinalLoss(), cells[11], name + " loss");
    ExpectNear6(r.FinalViolPercent(), cells[12], name + " violation rate");
  }

  // Lambda table: mean [min, max] over the two seeds.
  for (const char* lam : {"0.2", "0.4", "0.8"}) {
    const SyntheticRun& a = runs_.at(std::string("wm_sac-lambda") + lam + "-seed0");
    const SyntheticRun& b = runs_.at(std::string("wm_sac-lambda") + lam + "-seed1");
    const auto cells = Row(md, "### λ sweep", lam);
    ASSERT_EQ(cells.size(), 8u);
    EXPECT_EQ(cells[1], "2");
    ExpectSpread({a.FinalCritic(), b.FinalCritic()}, cells[2], std::string("critic ") + lam);
    ExpectSpread({a.FinalTrain(), b.FinalTrain()}, cells[3], std::string("train ") + lam);
    ExpectSpread({a.FinalTest(), b.FinalTest()}, cells[4], std::string("test ") + lam);
    ExpectSpread({a.FinalTrain() - a.FinalTest(), b.FinalTrain() - b.FinalTest()}, cells[5],
                 std::string("gap ") + lam);
    ExpectSpread({GapClosed(a.FinalTest()), GapClosed(b.FinalTest())}, cells[6],
                 std::string("closed ") + lam);
    ExpectSpread(
        {a.First([&](int d) { return a.Test(d); }, 10), b.First([&](int d) { return b.Test(d); }, 10)},
        cells[7], std::string("days 0-9 ") + lam);
  }

  // Error against MBO = MBO - method, per seed; WM-SAC at the best lambda (0.4).
  const SyntheticRun& mbo = runs_.at("mbo");
  auto errors = [&](const std::vector<std::string>& names, int metric) {
    std::vector<double> out;
    for (const auto& n : names) {
      const SyntheticRun& r = runs_.at(n);
      out.push_back(metric == 0   ? mbo.FinalTest() - r.FinalTest()
                    : metric == 1 ? mbo.FinalLoss() - r.FinalLoss()
                                  : mbo.FinalViolPercent() - r.FinalViolPercent());
    }
    return out;
  };
  const std::map<std::string, std::vector<std::string>> methods = {
      {"WMBO", {"wmbo"}},
      {"SAC", {"sac-seed0", "sac-seed1"}},
      {"WM-SAC-W", {"wm_sac_w"}},
      {"WM-SAC (λ=0.4)", {"wm_sac-lambda0.4-seed0", "wm_sac-lambda0.4-seed1"}}};
  for (const auto& [label, names] : methods) {
    const auto cells = Row(md, "### Error against MBO", label);
    ASSERT_EQ(cells.size(), 6u) << label;
    EXPECT_EQ(cells[1], std::to_string(names.size()));
    for (int m = 0; m < 3; ++m)
      ExpectSpread(errors(names, m), cells[2 + m], label + " error " + std::to_string(m));
    std::vector<double> closed;
    for (const auto& n : names) closed.push_back(GapClosed(runs_.at(n).FinalTest()));
    ExpectSpread(closed, cells[5], label + " gap closed");
  }
  EXPECT_NE(md.find("WM-SAC is shown at λ = 0.4"), std::string::npos);
  // The ratio line of SAC: mean |error| of SAC / mean |error| of WM-SAC for the reward.
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / v.size();
  };
  const double ratio =
      std::abs(mean(errors(methods.at("SAC"), 0))) / std::abs(mean(errors(methods.at("WM-SAC (λ=0.4)"), 0)));
  const size_t at = md.find("- SAC: reward ");
  ASSERT_NE(at, std::string::npos) << md;
  EXPECT_NEAR(std::stod(md.substr(at + 14)), ratio, 1e-5 * ratio);
  EXPECT_NE(md.find("(the paper on ieee33: reward and power loss at least 3.6, violation rate about 6)"),
            std::string::npos);
}

// The first day d from which every 10-day mean of r's testing reward is above
// the reference's by more than 1e-6 relative; -1 if never (computed here
// directly from the definition, with the synthetic closed forms).
int DayAbove(const SyntheticRun& r, const SyntheticRun& ref) {
  const int n = std::min(r.days, ref.days), w = 10;
  auto above = [&](int d) {
    double a = 0, b = 0;
    for (int i = d; i < d + w; ++i) a += r.Test(i) / w, b += ref.Test(i) / w;
    return a > b + 1e-6 * std::max(1.0, std::abs(b));
  };
  int first = -1;
  for (int d = n - w; d >= 0 && above(d); --d) first = d;
  return first;
}

TEST_F(ReportTest, WholeRunTableCountsEveryDay) {
  ASSERT_EQ(Report(), 0) << ReadText(dir_ / "report.log");
  const std::string md = ReadText(dir_ / "out/summary.md");
  const std::map<std::string, std::vector<std::string>> methods = {
      {"MBO", {"mbo"}},
      {"WMBO", {"wmbo"}},
      {"SAC", {"sac-seed0", "sac-seed1"}},
      {"WM-SAC-W", {"wm_sac_w"}},
      {"WM-SAC (λ=0.2)", {"wm_sac-lambda0.2-seed0", "wm_sac-lambda0.2-seed1"}},
      {"WM-SAC (λ=0.8)", {"wm_sac-lambda0.8-seed0", "wm_sac-lambda0.8-seed1"}}};
  int crossings = 0;
  for (const auto& [label, names] : methods) {
    const auto cells = Row(md, "### The whole run", label);
    ASSERT_EQ(cells.size(), 9u) << label;
    EXPECT_EQ(cells[1], std::to_string(names.size())) << label;
    std::vector<double> early, worst, train, steps, excursion;
    std::string above;
    for (const auto& n : names) {
      const SyntheticRun& r = runs_.at(n);
      early.push_back(r.First([&](int d) { return r.Test(d); }, 10));
      train.push_back(r.First([&](int d) { return r.Train(d); }, r.days));
      double w = r.Test(0), viol = 0, exc = 0;
      for (int d = 0; d < r.days; ++d) {
        w = std::min(w, r.Test(d));
        viol += r.Viol(d);
        exc = std::max(exc, r.TestVmax(d) - 1.05);
      }
      worst.push_back(w);
      steps.push_back(std::round(96 * viol));
      excursion.push_back(exc);
      const int day = DayAbove(r, runs_.at("wmbo"));
      crossings += day > 0;
      above += (above.empty() ? "" : ", ") + (day < 0 ? std::string("never") : std::to_string(day));
    }
    ExpectSpread(early, cells[3], label + " days 0-9");
    ExpectSpread(worst, cells[4], label + " worst day");
    ExpectSpread(train, cells[5], label + " training reward");
    ExpectSpread(steps, cells[6], label + " violating steps");
    ExpectSpread(excursion, cells[7], label + " excursion");
    EXPECT_EQ(cells[8], label == "WMBO" ? "–" : above) << label;
  }
  EXPECT_EQ(crossings, 2) << "the synthetic SAC seeds pass WMBO mid-run, so the test sees a real crossing";
}

TEST_F(ReportTest, ChosenLambdaAndBadInput) {
  ASSERT_EQ(Report("--wm-lambda ieee33=0.8"), 0) << ReadText(dir_ / "report.log");
  const std::string md = ReadText(dir_ / "out/summary.md");
  EXPECT_FALSE(Row(md, "### Error against MBO", "WM-SAC (λ=0.8)").empty());
  EXPECT_EQ(Report("--final-days 0"), 2);
  const int status =
      std::system((kReport + " " + (dir_ / "nothing") + " --out " + (dir_ / "o") + " 2>/dev/null").c_str());
  EXPECT_EQ(WEXITSTATUS(status), 2);
}

// One run alone, with the baselines it evaluated beside itself (days.csv's
// mbo_* / wmbo_* columns): the report draws the comparison with them and
// measures the error against MBO from its columns.
TEST(ReportBaselines, OneRunIsComparedWithTheBaselinesBesideIt) {
  TempDir dir;
  const std::string run = dir / "run";
  WriteText(run + "/config.yaml",
            "run:\n  name: one\n  seed: 0\nnetwork:\n  feeder: ieee33\n"
            "algorithm:\n  name: wm_sac\n  lambda: 0.1\n");
  WriteText(run + "/status.txt", "done\n");
  std::string csv =
      "day,train_reward,test_reward,loss_mw,test_loss_mw,violation_rate,test_violation_rate,vmin,vmax,test_"
      "vmin,"
      "test_vmax,critic_loss,actor_loss,alpha,mbo_reward,mbo_loss_mw,mbo_violation_rate,wmbo_reward,wmbo_"
      "loss_mw,"
      "wmbo_violation_rate,pf_failures\n";
  double mbo_error = 0;
  const int days = 20;
  for (int d = 0; d < days; ++d) {
    const double test = -4.3 + 0.01 * d, mbo = -4.1 + 0.02 * std::sin(d), wmbo = -4.25 - 0.01 * std::cos(d);
    mbo_error += (mbo - test) / days;
    char row[512];
    std::snprintf(row, sizeof row,
                  "%d,%.9g,%.9g,%.9g,%.9g,0,0,0.96,1.04,0.96,1.04,0.01,,,%.9g,%.9g,0,%.9g,%.9g,0,0\n", d,
                  test - 1, test, -test, -test, mbo, -mbo, wmbo, -wmbo);
    csv += row;
  }
  WriteText(run + "/days.csv", csv);
  const std::string cmd = kReport + " " + run + " --out " + (dir / "out") + " > " + (dir / "log") + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << ReadText(dir / "log");
  ExpectPng(dir / "out/comparison_ieee33.png", 1000, 400);
  EXPECT_NE(ReadText(dir / "log").find("figure " + (dir / "out/comparison_ieee33.png")), std::string::npos);
  const std::string md = ReadText(dir / "out/summary.md");
  EXPECT_NE(md.find("MBO is the baseline evaluated beside run"), std::string::npos) << md;
  const auto cells = Row(md, "### Error against MBO", "WM-SAC (λ=0.1)");
  ASSERT_EQ(cells.size(), 6u) << md;
  ExpectNear6(mbo_error, cells[2], "reward error against the MBO column");
  EXPECT_FALSE(Row(md, "### Error against MBO", "WMBO").empty());
  // The runs table lists the run itself, not the baselines.
  EXPECT_EQ(md.find("[MBO baseline]"), std::string::npos) << md;

  // trainer --evaluate's output (no status.txt; its summary.yaml names the
  // run it evaluated) is reported as an evaluation, not an unknown state.
  const std::string evaluated = dir / "evaluated";
  fs::create_directories(evaluated);
  WriteText(evaluated + "/config.yaml", ReadText(run + "/config.yaml"));
  WriteText(evaluated + "/days.csv", csv);
  WriteText(evaluated + "/summary.yaml", "status: done\nevaluation_of: " + run + "\n");
  const std::string cmd2 =
      kReport + " " + evaluated + " --out " + (dir / "out2") + " > " + (dir / "log2") + " 2>&1";
  ASSERT_EQ(std::system(cmd2.c_str()), 0) << ReadText(dir / "log2");
  const auto row = Row(ReadText(dir / "out2/summary.md"), "### Runs", "evaluated");
  ASSERT_GE(row.size(), 5u);
  EXPECT_EQ(row[4], "evaluation");
}

// The local controllers (docs/EXPERIMENT_AXES.md): their baseline columns
// beside a run are compared like MBO's and WMBO's, a residual run on the
// volt-var curve is a method of its own, and a run under another reference-
// model error is reported in a section of its own.
TEST(ReportLocal, TheLocalBaselinesARunOnTheCurveAndAnotherModelErrorAreApart) {
  TempDir dir;
  auto write_run = [&](const std::string& name, const std::string& algorithm_keys) {
    const std::string run = dir / name;
    WriteText(run + "/config.yaml", "run:\n  name: " + name + "\n  seed: 0\nnetwork:\n  feeder: ieee33\n" +
                                        "algorithm:\n  name: wm_sac\n  lambda: 0.1\n" + algorithm_keys);
    WriteText(run + "/status.txt", "done\n");
    std::string csv =
        "day,train_reward,test_reward,loss_mw,test_loss_mw,violation_rate,test_violation_rate,vmin,vmax,"
        "test_vmin,test_vmax,critic_loss,actor_loss,alpha,mbo_reward,mbo_loss_mw,mbo_violation_rate,"
        "wmbo_reward,wmbo_loss_mw,wmbo_violation_rate,pf_failures,volt_var_reward,volt_var_loss_mw,"
        "volt_var_violation_rate,droop_reward,droop_loss_mw,droop_violation_rate\n";
    for (int d = 0; d < 20; ++d) {
      const double test = -4.3 + 0.01 * d, mbo = -4.1, wmbo = -4.25, vv = -5.4 + 0.001 * d, droop = -5.5;
      char row[600];
      std::snprintf(row, sizeof row,
                    "%d,%.9g,%.9g,%.9g,%.9g,0,0,0.96,1.04,0.96,1.04,0.01,,,%.9g,%.9g,0,%.9g,%.9g,0,0,"
                    "%.9g,%.9g,0,%.9g,%.9g,0\n",
                    d, test - 1, test, -test, -test, mbo, -mbo, wmbo, -wmbo, vv, -vv, droop, -droop);
      csv += row;
    }
    WriteText(run + "/days.csv", csv);
  };
  write_run("paper", "");
  write_run("on_curve", "  base: volt_var\n");
  write_run("per_line", "  reference_error: per_line\n  rx_scale: 1\n");
  write_run("switched", "topology:\n  mode: random\n  applies_to: field\n");
  const std::string cmd = kReport + " " + (dir / "paper") + " " + (dir / "on_curve") + " " +
                          (dir / "per_line") + " " + (dir / "switched") + " --out " + (dir / "out") + " > " +
                          (dir / "log") + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << ReadText(dir / "log");
  const std::string md = ReadText(dir / "out/summary.md");
  // MBO - volt-var over the final days: -4.1 - mean(-5.4 + 0.001 d, d = 0..19) = 1.2905.
  const auto vv = Row(md, "### Error against MBO", "volt-var (IEEE 1547 B)");
  ASSERT_EQ(vv.size(), 6u) << md;
  ExpectNear6(-4.1 - (-5.4 + 0.001 * 9.5), vv[2], "the volt-var baseline's reward error");
  EXPECT_FALSE(Row(md, "### Error against MBO", "WM-SAC on volt-var (IEEE 1547 B) (λ=0.1)").empty()) << md;
  EXPECT_NE(md.find("## ieee33 [reference model: per-line R, X (lognormal, sigma 0.2, seed 0)]"),
            std::string::npos)
      << md;
  // A topology that changes is an experiment of its own, named by its switching.
  EXPECT_NE(md.find("## ieee33 [topology random (1 exchange a day, p 1, seed 0) in field]"),
            std::string::npos)
      << md;
}

// Runs of the three safety modes (docs/SAFETY.md): the paper's tables use the
// `none` runs only, the hard-limits table compares the modes with numbers
// that follow from the synthetic days, and its figure is drawn.
TEST(ReportSafety, TheHardLimitsTableComparesTheSafetyModes) {
  TempDir dir;
  const int days = 60;
  // (name, algorithm, mode, seed, test reward offset, testing violation rate on every third day)
  struct Spec {
    std::string name, algorithm, mode;
    int seed;
    double reward, viol;
  };
  const std::vector<Spec> specs = {{"mbo", "mbo", "none", 0, -4.0, 0.0},
                                   {"sac-none", "sac", "none", 0, -4.5, 0.03125},
                                   {"sac-projection-0", "sac", "projection", 0, -4.6, 0.0},
                                   {"sac-projection-1", "sac", "projection", 1, -4.7, 0.0},
                                   {"sac-lagrangian", "sac", "lagrangian", 0, -4.55, 0.0104166667}};
  for (const Spec& sp : specs) {
    const std::string run = dir / ("runs/" + sp.name);
    WriteText(run + "/config.yaml", "run:\n  name: " + sp.name + "\n  seed: " + std::to_string(sp.seed) +
                                        "\nnetwork:\n  feeder: ieee33\nalgorithm:\n  name: " + sp.algorithm +
                                        "\nsafety:\n  mode: " + sp.mode + "\n");
    WriteText(run + "/status.txt", "done\n");
    std::string csv =
        "day,train_reward,test_reward,loss_mw,test_loss_mw,violation_rate,test_violation_rate,vmin,vmax,test_"
        "vmin,"
        "test_vmax,critic_loss,actor_loss,alpha,pf_failures";
    if (sp.mode != "none") csv += ",cost,test_cost,corrected_rate,test_corrected_rate,multiplier";
    csv += "\n";
    for (int d = 0; d < days; ++d) {
      const double viol = d % 3 == 0 ? sp.viol : 0.0;
      char row[512];
      std::snprintf(row, sizeof row, "%d,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,0.96,1.04,0.96,%.9g,,,,0", d,
                    sp.reward - 1, sp.reward, -sp.reward, -sp.reward, 2 * viol, viol, viol > 0 ? 1.06 : 1.04);
      csv += row;
      if (sp.mode == "projection") {
        std::snprintf(row, sizeof row, ",0,0,%.9g,0.1,", 0.25 + 0.01 * sp.seed);
        csv += row;
      } else if (sp.mode == "lagrangian") {
        std::snprintf(row, sizeof row, ",0.01,0.005,,,%.9g", 50.0 + d);
        csv += row;
      }
      csv += "\n";
    }
    WriteText(run + "/days.csv", csv);
  }
  const std::string cmd =
      kReport + " " + (dir / "runs") + " --out " + (dir / "out") + " > " + (dir / "log") + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << ReadText(dir / "log");
  ExpectPng(dir / "out/hard_limits_ieee33.png", 800, 300);
  const std::string md = ReadText(dir / "out/summary.md");
  // The row of (method, mode) in the hard-limits table.
  auto row = [&](const std::string& mode) {
    bool in = false;
    for (const std::string& line : Lines(md)) {
      if (line.rfind("#", 0) == 0) in = line.rfind("### Hard limits", 0) == 0;
      if (in && line.rfind("| SAC | " + mode + " |", 0) == 0) {
        std::vector<std::string> cells;
        for (size_t pos = 1, next; (next = line.find('|', pos)) != std::string::npos; pos = next + 1) {
          std::string c = line.substr(pos, next - pos);
          c.erase(0, c.find_first_not_of(' '));
          c.erase(c.find_last_not_of(' ') + 1);
          cells.push_back(c);
        }
        return cells;
      }
    }
    ADD_FAILURE() << "no hard-limits row for SAC, " << mode << "\n" << md;
    return std::vector<std::string>{};
  };
  const auto none = row("none"), projection = row("projection"), lagrangian = row("lagrangian");
  ASSERT_EQ(none.size(), 15u);
  ASSERT_EQ(projection.size(), 15u);
  ASSERT_EQ(lagrangian.size(), 15u);
  // 20 violating days (d % 3 == 0) of 3 steps (0.03125 x 96) over the run; 16 of them (days 12 to
  // 57) in the final 50 days.
  EXPECT_EQ(none[4], "60");
  EXPECT_EQ(none[5], "48");
  EXPECT_EQ(none[6], "120");  // training: twice the rate
  ExpectNear6(0.01, none[7], "largest excursion, 1.06 - 1.05");
  EXPECT_EQ(projection[2], "2");
  EXPECT_EQ(projection[4], "0 [0, 0]");
  ExpectSpread({-4.6, -4.7}, projection[8], "projection's testing reward");
  ExpectSpread({100.0 * (-4.6 + 4.0) / 4.0, 100.0 * (-4.7 + 4.0) / 4.0}, projection[9], "vs MBO");
  ExpectSpread({25.0, 26.0}, projection[12], "layer corrects");
  EXPECT_EQ(projection[14], "–");
  EXPECT_EQ(lagrangian[12], "–");
  ExpectNear6(50.0 + days - 1, lagrangian[14], "final multiplier");
  EXPECT_EQ(lagrangian[4], "20");  // 1 step on each of 20 days
  // The paper's tables hold the none runs only: one SAC row in the runs' comparison.
  EXPECT_FALSE(Row(md, "### Error against MBO", "SAC").empty());
  EXPECT_NE(md.find("| sac-projection-0 | SAC (projection) |"), std::string::npos) << md;
}

}  // namespace
}  // namespace vvc::apps
