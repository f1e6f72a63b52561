// OpenDSS scripts as multiphase networks (grid/opendss.h): the IEEE 13-node
// feeder read from its published script and solved, against OpenDSS's own
// solution of the same script (tests/data/opendss/ieee13, whose README names
// the source), with the regulators' taps fixed at OpenDSS's final taps and
// under our regulator control from tap 0; and scripts with mistakes, named
// by file, line and element.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "test_util.h"
#include "vvc/core/error.h"
#include "vvc/grid/multiphase.h"
#include "vvc/grid/opendss.h"

namespace vvc::grid {
namespace {

const std::string kData = std::string(VVC_SOURCE_DIR) + "/tests/data/opendss/";

struct Reference {
  double vm_pu, va_deg;
};

// bus.node -> (vm, va) from a ref_*.csv (bus,node,vm_pu,va_deg,...). With
// `from_volts`, the magnitude is the file's vm_volts over its basekv_ll's
// line-to-neutral volts: IEEE 123's export rounds vm_pu to 4 decimals but
// its volts to 0.01 V, 4e-6 pu.
std::map<std::string, Reference> ReadReference(const std::string& path, bool from_volts = false) {
  const test::CsvTable csv(path);
  std::map<std::string, Reference> out;
  for (size_t r = 0; r < csv.size(); ++r) {
    const double magnitude =
        from_volts ? csv.Number(r, "vm_volts") / (csv.Number(r, "basekv_ll") * 1e3 / std::sqrt(3.0))
                   : csv.Number(r, "vm_pu");
    out[csv.At(r, "bus") + "." + csv.At(r, "node")] = {magnitude, csv.Number(r, "va_deg")};
  }
  return out;
}

struct Comparison {
  double worst_vm = 0.0, worst_va = 0.0;
  double mean_vm = 0.0;  // signed: ours minus the reference
  std::string worst_vm_node, worst_va_node;
  int compared = 0, missing = 0;
};

Comparison Compare(const MultiphaseResult& r, const std::map<std::string, Reference>& ref) {
  Comparison c;
  for (const auto& [node, expected] : ref) {
    const auto it = std::find(r.node_names.begin(), r.node_names.end(), node);
    if (it == r.node_names.end()) {
      ++c.missing;
      continue;
    }
    const size_t k = static_cast<size_t>(it - r.node_names.begin());
    ++c.compared;
    const double dvm = std::fabs(r.node_vm_pu[k] - expected.vm_pu);
    c.mean_vm += r.node_vm_pu[k] - expected.vm_pu;
    const double dva = std::fabs(std::remainder(r.node_va_deg[k] - expected.va_deg, 360.0));
    if (dvm > c.worst_vm) c.worst_vm = dvm, c.worst_vm_node = node;
    if (dva > c.worst_va) c.worst_va = dva, c.worst_va_node = node;
  }
  if (c.compared > 0) c.mean_vm /= c.compared;
  return c;
}

void FixTaps(MultiphaseNetwork& net, const std::vector<double>& taps) {
  ASSERT_EQ(net.regulators.size(), taps.size());
  for (size_t i = 0; i < taps.size(); ++i) {
    const MpRegulator& r = net.regulators[i];
    net.transformers[r.transformer].windings[r.winding].tap = taps[i];
  }
}

TEST(OpenDss, TheIeee13ScriptReadsAsOpenDssReadsIt) {
  const OpenDssCircuit c = ReadOpenDss(kData + "ieee13/IEEE13Nodeckt.dss");
  const MultiphaseNetwork& net = c.network;
  EXPECT_EQ(net.name, "ieee13nodeckt");
  // grep -ic "^new line\." IEEE13Nodeckt.dss: 12; transformers 5, loads 15, capacitors 2, regcontrols 3.
  EXPECT_EQ(net.lines.size(), 12u);
  EXPECT_EQ(net.transformers.size(), 5u);
  EXPECT_EQ(net.loads.size(), 15u);
  EXPECT_EQ(net.capacitors.size(), 2u);
  EXPECT_EQ(net.regulators.size(), 3u);
  EXPECT_EQ(c.voltage_bases, (std::vector<double>{115, 4.16, 0.48}));
  EXPECT_TRUE(c.regulate);
  ASSERT_FALSE(c.skipped.empty());
  EXPECT_NE(c.skipped.back().find("buscoords"), std::string::npos);
  // Line 650632: mtx601 (ohm per mile) over 2000 ft.
  const MpLine& first = net.lines[0];
  EXPECT_EQ(first.name, "650632");
  EXPECT_NEAR(first.z_ohm(0, 0).real(), 0.3465 * 2000 * 0.3048 / 1609.344, 1e-12);
  EXPECT_NEAR(first.z_ohm(2, 1).imag(), 0.3849 * 2000 * 0.3048 / 1609.344, 1e-12);
  EXPECT_EQ(net.bus_names[first.from.bus], "rg60");
  // The 4.16 kV buses and the 0.48 kV one.
  EXPECT_DOUBLE_EQ(net.bus_kv_base[net.FindBus("671")], 4.16);
  EXPECT_DOUBLE_EQ(net.bus_kv_base[net.FindBus("634")], 0.48);
  EXPECT_DOUBLE_EQ(net.bus_kv_base[net.FindBus("sourcebus")], 115);
}

// OpenDSS's solution of the script (regulators controlling: taps 9, 6, 9).
TEST(OpenDss, TheIeee13SolutionIsOpenDssAtItsTaps) {
  OpenDssCircuit c = ReadOpenDss(kData + "ieee13/IEEE13Nodeckt.dss");
  const auto ref = ReadReference(kData + "ieee13/ref_opendss_dsscapi.csv");
  ASSERT_EQ(ref.size(), 41u);
  FixTaps(c.network, {1.05625, 1.0375, 1.05625});
  MultiphasePowerFlowOptions o = c.PowerFlowOptions();
  o.regulate = false;
  MultiphasePowerFlow pf(c.network, o);
  const MultiphaseResult& r = pf.Solve();
  ASSERT_TRUE(r.converged()) << ToString(r.status);
  const Comparison cmp = Compare(r, ref);
  EXPECT_EQ(cmp.missing, 0);
  EXPECT_EQ(cmp.compared, 41);
  RecordProperty("worst_vm_pu", std::to_string(cmp.worst_vm));
  RecordProperty("worst_va_deg", std::to_string(cmp.worst_va));
  EXPECT_LT(cmp.worst_vm, 1e-4) << cmp.worst_vm_node;
  EXPECT_LT(cmp.worst_va, 0.01) << cmp.worst_va_node;  // measured: 2.0e-5 pu, 0.0005 degrees

  // Under our control from tap 0, the regulators reach OpenDSS's taps.
  OpenDssCircuit again = ReadOpenDss(kData + "ieee13/IEEE13Nodeckt.dss");
  MultiphasePowerFlow regulated(again.network, again.PowerFlowOptions());
  const MultiphaseResult& g = regulated.Solve();
  ASSERT_TRUE(g.converged());
  ASSERT_EQ(g.taps.size(), 3u);
  EXPECT_NEAR(g.taps[0], 1.05625, 1e-12);
  EXPECT_NEAR(g.taps[1], 1.0375, 1e-12);
  EXPECT_NEAR(g.taps[2], 1.05625, 1e-12);
  EXPECT_GT(g.control_iterations, 0);
  EXPECT_LT(Compare(g, ref).worst_vm, 1e-4);
}

// Taps by the regulated transformer's name.
void FixTapsOf(MultiphaseNetwork& net, const std::map<std::string, double>& taps) {
  for (const auto& [name, tap] : taps) {
    bool found = false;
    for (const MpRegulator& r : net.regulators) {
      if (net.transformers[r.transformer].name != name) continue;
      net.transformers[r.transformer].windings[r.winding].tap = tap;
      found = true;
    }
    EXPECT_TRUE(found) << name;
  }
}

// IEEE 123 with Kersting's taps fixed, against OpenDSS's export of the same
// script at those taps (angles to 0.1 degree, magnitudes to 5 digits there).
TEST(OpenDss, TheIeee123SolutionIsOpenDssAtTheIeeeTaps) {
  OpenDssCircuit c = ReadOpenDss(kData + "ieee123/IEEE123Master.dss");
  EXPECT_EQ(c.network.regulators.size(), 7u);
  FixTapsOf(c.network, {{"reg1a", 1.04375},
                        {"reg2a", 0.99375},
                        {"reg3a", 1.0},
                        {"reg3c", 0.99375},
                        {"reg4a", 1.05},
                        {"reg4b", 1.00625},
                        {"reg4c", 1.03125}});
  MultiphasePowerFlowOptions o = c.PowerFlowOptions();
  o.regulate = false;
  MultiphasePowerFlow pf(c.network, o);
  const MultiphaseResult& r = pf.Solve();
  ASSERT_TRUE(r.converged()) << ToString(r.status);
  auto ref = ReadReference(kData + "ieee123/opendss_export_bazrafshan/ref_opendss_kersting_taps.csv",
                           /*from_volts=*/true);
  // Bus 610 is the ungrounded delta secondary of XFM1: its line-to-ground
  // voltages float (only the anti-float reactances tie them to ground), so
  // its line-to-line voltages are compared instead.
  std::map<std::string, Reference> at_610;
  for (const char* node : {"610.1", "610.2", "610.3"}) {
    at_610[node] = ref.at(node);
    ref.erase(node);
  }
  const Comparison cmp = Compare(r, ref);
  const auto phasor = [](double vm, double va) { return std::polar(vm, va * M_PI / 180.0); };
  const auto ours = [&](const std::string& node) {
    const size_t k = std::find(r.node_names.begin(), r.node_names.end(), node) - r.node_names.begin();
    return phasor(r.node_vm_pu[k], r.node_va_deg[k]);
  };
  double worst_ll = 0.0;
  for (const auto& [a, b] : {std::pair{"610.1", "610.2"}, {"610.2", "610.3"}, {"610.3", "610.1"}}) {
    const Complex expected =
        phasor(at_610[a].vm_pu, at_610[a].va_deg) - phasor(at_610[b].vm_pu, at_610[b].va_deg);
    worst_ll =
        std::max(worst_ll, std::abs(std::abs(ours(a) - ours(b)) - std::abs(expected)) / std::sqrt(3.0));
  }
  RecordProperty("worst_610_ll_pu", std::to_string(worst_ll));
  // The export's angles are rounded to 0.1 degree: the line-to-line
  // differences of its rounded phasors are good to 2 x 0.05 degrees, 1.7e-3.
  EXPECT_LT(worst_ll, 2e-3);  // measured: 8.2e-4
  RecordProperty("mean_vm_pu", std::to_string(cmp.mean_vm));
  RecordProperty("worst_vm_pu", std::to_string(cmp.worst_vm));
  RecordProperty("worst_va_deg", std::to_string(cmp.worst_va));
  RecordProperty("compared", std::to_string(cmp.compared));
  EXPECT_EQ(cmp.missing, 0);
  EXPECT_GT(cmp.compared, 260);
  // Measured: 8.0e-5, our magnitudes higher by 4.6e-5 on average, growing
  // along the feeder (docs/THREE_PHASE.md).
  EXPECT_LT(cmp.worst_vm, 1e-4) << cmp.worst_vm_node;
  EXPECT_LT(cmp.worst_va, 0.06) << cmp.worst_va_node;  // the export's rounding (0.05) and 0.0008
}

// IEEE 34 through its own run script (the master compiled twice, the IEEE
// taps fixed by edits, ControlMode=OFF), against a third party's OpenDSS
// solution of that run (magnitudes only: tests/data/opendss/README.md).
TEST(OpenDss, TheIeee34RunScriptSolvesAsOpenDssAtTheIeeeTaps) {
  const OpenDssCircuit c = ReadOpenDss(kData + "ieee34/Run_IEEE34Mod1.dss");
  EXPECT_FALSE(c.regulate);  // Set Controlmode=OFF
  ASSERT_EQ(c.network.regulators.size(), 6u);
  MultiphasePowerFlow pf(c.network, c.PowerFlowOptions());
  const MultiphaseResult& r = pf.Solve();
  ASSERT_TRUE(r.converged()) << ToString(r.status);
  EXPECT_EQ(r.control_iterations, 0);
  EXPECT_NEAR(r.taps[0], 1.075, 1e-12);  // reg1a: tap 12
  const test::CsvTable csv(kData + "ieee34/ref_opendss_thirdparty_ieee_taps_vm_only.csv");
  double worst = 0.0;
  std::string worst_node;
  int compared = 0;
  for (size_t row = 0; row < csv.size(); ++row) {
    const std::string node = csv.At(row, "bus") + "." + csv.At(row, "node");
    const auto it = std::find(r.node_names.begin(), r.node_names.end(), node);
    ASSERT_NE(it, r.node_names.end()) << node;
    const double d = std::fabs(r.node_vm_pu[it - r.node_names.begin()] - csv.Number(row, "vm_pu"));
    if (d > worst) worst = d, worst_node = node;
    ++compared;
  }
  RecordProperty("worst_vm_pu", std::to_string(worst));
  EXPECT_GT(compared, 80);
  EXPECT_LT(worst, 1e-4) << worst_node;  // measured: 8e-6
}

// IEEE 37 (all loads delta, an open-delta regulator, a delta-delta
// substation: no ground reference but the anti-float reactances) at the
// IEEE taps, against the IEEE document's line-to-line voltages (Kersting's
// own program, not OpenDSS: its line and load models differ, README).
TEST(OpenDss, TheIeee37LineToLineVoltagesAreTheIeeeTables) {
  OpenDssCircuit c = ReadOpenDss(kData + "ieee37/ieee37.dss");
  FixTapsOf(c.network, {{"reg1a", 1.04375}, {"reg1c", 1.025}});
  // The IEEE tables hold bus 799 at 1 pu (the script's source sits behind a
  // 230/4.8 kV substation transformer with 8 % reactance, which drops 5 %):
  // the source moves to 799, as the document's.
  MultiphaseNetwork& net = c.network;
  ASSERT_EQ(net.transformers[0].name, "subxf");
  const int sub_lv = net.transformers[0].windings[1].terminal.bus;
  net.transformers.erase(net.transformers.begin());
  for (MpRegulator& g : net.regulators) --g.transformer;
  net.source.terminal = {sub_lv, {1, 2, 3}};
  net.source.kv_ll = 4.8;
  net.source.pu = 1.0;
  net.source.z_ohm = Complex(1e-6, 0.0) * Eigen::Matrix3cd::Identity();
  AssignVoltageBases(net, c.voltage_bases);
  // Kersting's regulators are ideal; the script's have 1 % reactance
  // (0.6 to 1.3 % drop at this load), which would shift every voltage
  // downstream by that much.
  for (MpRegulator& g : net.regulators) {
    MpTransformer& t = net.transformers[g.transformer];
    t.xhl_percent = 1e-4;
    t.windings[0].r_percent = t.windings[1].r_percent = 1e-5;
  }
  MultiphasePowerFlowOptions o = c.PowerFlowOptions();
  o.regulate = false;
  MultiphasePowerFlow pf(c.network, o);
  const MultiphaseResult& r = pf.Solve();
  ASSERT_TRUE(r.converged()) << ToString(r.status);
  const test::CsvTable csv(kData + "ieee37/ref_ieee_published_ll.csv");
  double worst = 0.0;
  std::string worst_pair;
  int compared = 0;
  const auto phasor = [&](const std::string& node) {
    const auto it = std::find(r.node_names.begin(), r.node_names.end(), node);
    EXPECT_NE(it, r.node_names.end()) << node;
    if (it == r.node_names.end()) return Complex(0.0);
    const size_t k = static_cast<size_t>(it - r.node_names.begin());
    return std::polar(r.node_vm_pu[k], r.node_va_deg[k] * M_PI / 180.0);
  };
  for (size_t row = 0; row < csv.size(); ++row) {
    const std::string& opendss_bus = csv.At(row, "opendss_bus");
    const std::string& pair = csv.At(row, "node_pair");
    if (opendss_bus.empty()) continue;  // Kersting's internal transformer node
    const std::string a = opendss_bus + "." + pair.substr(0, 1), b = opendss_bus + "." + pair.substr(2, 1);
    // Line-to-line in per unit of the line-to-line base: |Va - Vb| / sqrt 3.
    const double ours = std::abs(phasor(a) - phasor(b)) / std::sqrt(3.0);
    const double d = std::fabs(ours - csv.Number(row, "vll_pu"));
    if (d > worst) worst = d, worst_pair = opendss_bus + " " + pair;
    ++compared;
  }
  RecordProperty("worst_vll_pu", std::to_string(worst));
  EXPECT_GT(compared, 100);
  EXPECT_LT(worst, 5e-4) << worst_pair;  // measured: 7.1e-5
}

// The built-in feeders are the published scripts, read the same way: the
// same network, the same solution, bit for bit, as reading tests/data.
TEST(OpenDss, BuiltinFeedersAreThePublishedScripts) {
  const std::vector<std::pair<std::string, std::string>> feeders = {{"ieee13", "ieee13/IEEE13Nodeckt.dss"},
                                                                    {"ieee34", "ieee34/ieee34Mod1.dss"},
                                                                    {"ieee37", "ieee37/ieee37.dss"},
                                                                    {"ieee123", "ieee123/IEEE123Master.dss"}};
  ASSERT_EQ(BuiltinThreePhaseNames(), (std::vector<std::string>{"ieee13", "ieee34", "ieee37", "ieee123"}));
  for (const auto& [name, file] : feeders) {
    SCOPED_TRACE(name);
    const OpenDssCircuit built_in = BuiltinOpenDss(name), from_file = ReadOpenDss(kData + file);
    EXPECT_EQ(built_in.network.bus_names, from_file.network.bus_names);
    EXPECT_EQ(built_in.network.loads.size(), from_file.network.loads.size());
    EXPECT_EQ(built_in.regulate, from_file.regulate);
    MultiphasePowerFlow a(built_in.network, built_in.PowerFlowOptions());
    MultiphasePowerFlow b(from_file.network, from_file.PowerFlowOptions());
    const MultiphaseResult ra = a.Solve(), rb = b.Solve();
    ASSERT_TRUE(ra.converged()) << ToString(ra.status);
    EXPECT_EQ(ra.node_names, rb.node_names);
    EXPECT_EQ(ra.node_vm_pu, rb.node_vm_pu);
    EXPECT_EQ(ra.taps, rb.taps);
  }
  try {
    BuiltinOpenDss("ieee8500");
    ADD_FAILURE() << "an unknown feeder was accepted";
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ieee123"), std::string::npos) << e.what();
  }
}

std::string ErrorOf(const std::string& script) {
  try {
    ReadOpenDssText(script, "bad.dss", "");
  } catch (const core::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(OpenDss, MistakesAreNamedByFileLineAndElement) {
  const std::string head = "new circuit.x basekv=4.16 bus1=s\n";
  const std::string unknown_class = ErrorOf(head + "new storage.b1 bus1=s\n");
  EXPECT_NE(unknown_class.find("bad.dss:2"), std::string::npos) << unknown_class;
  EXPECT_NE(unknown_class.find("storage"), std::string::npos) << unknown_class;
  const std::string unknown_property = ErrorOf(head + "new load.l1 bus1=s kw=1\n~ kwh=3\n");
  EXPECT_NE(unknown_property.find("bad.dss:2"), std::string::npos) << unknown_property;
  EXPECT_NE(unknown_property.find("kwh"), std::string::npos) << unknown_property;
  EXPECT_NE(ErrorOf(head + "new line.a bus1=s bus2=t linecode=none\n").find("linecode none"),
            std::string::npos);
  EXPECT_NE(ErrorOf(head + "set mode=daily\n").find("Set mode"), std::string::npos);
  EXPECT_NE(ErrorOf(head + "new transformer.t windings=3\n").find("two-winding"), std::string::npos);
  EXPECT_NE(ErrorOf(head + "new load.l bus1=s model=3\n").find("model 3"), std::string::npos);
  EXPECT_NE(ErrorOf(head + "new line.a bus1=s bus2=t length=1 units=furlong\n").find("furlong"),
            std::string::npos);
  EXPECT_NE(ErrorOf("new line.a bus1=s bus2=t\n").find("no circuit"), std::string::npos);
  EXPECT_NE(ErrorOf(head + "edit load.none kw=3\n").find("not defined"), std::string::npos);
  EXPECT_NE(ErrorOf(head + "dance\n").find("'dance' is not supported"), std::string::npos);
  // A bus the source does not reach.
  EXPECT_NE(ErrorOf(head + "new load.l bus1=far kw=1\n").find("far"), std::string::npos);
  EXPECT_EQ(ErrorOf(head + "new load.l bus1=s kw=1 kv=4.16\n"), "");
}

}  // namespace
}  // namespace vvc::grid
