// OpenDSS scripts as multiphase networks (grid/opendss.h): the commands of
// grid/src/opendss_script.h applied, in order, to typed element states with
// OpenDSS's defaults; the network is assembled from them at the end (so a
// line may name a linecode defined later, which OpenDSS would refuse).
#include "vvc/grid/opendss.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "builtin_opendss_data.h"
#include "opendss_script.h"
#include "vvc/core/error.h"

namespace vvc::grid {
namespace {

using core::InputError;
using dss::Command;
using dss::Lower;
using dss::Property;
constexpr double kPi = 3.14159265358979323846;

[[noreturn]] void Fail(const Command& cmd, const std::string& what) {
  throw InputError(cmd.Where() + ": " + what);
}

// A bus reference "671.1.3": the name (lower case) and the conductors given.
struct BusSpec {
  std::string name;
  std::vector<int> conductors;
  bool given = false;
};

BusSpec ParseBus(const Command& cmd, const std::string& text) {
  BusSpec b;
  b.given = true;
  const std::string lower = Lower(text);
  size_t dot = lower.find('.');
  b.name = lower.substr(0, dot);
  if (b.name.empty()) Fail(cmd, "empty bus name in '" + text + "'");
  while (dot != std::string::npos) {
    const size_t next = lower.find('.', dot + 1);
    const std::string part =
        lower.substr(dot + 1, next == std::string::npos ? std::string::npos : next - dot - 1);
    if (part.empty() || part.find_first_not_of("0123456789") != std::string::npos || part.size() > 4)
      Fail(cmd, "bus '" + text + "': node '" + part + "' is not a number");
    b.conductors.push_back(std::stoi(part));
    dot = next;
  }
  return b;
}

// The conductors of a terminal with `count` of them: those given, the rest
// OpenDSS's defaults (Circuit.pas: conductor k <= phases is node k, every
// conductor past the phases is ground: a wye's neutral, and the second end
// of a single-phase delta load given one node).
std::vector<int> Conductors(const BusSpec& b, int count, int phases) {
  std::vector<int> out(count);
  for (int k = 0; k < count; ++k) out[k] = k < phases ? k + 1 : 0;
  for (size_t k = 0; k < b.conductors.size() && static_cast<int>(k) < count; ++k) out[k] = b.conductors[k];
  return out;
}

// The conductors of a load, capacitor or winding terminal (OpenDSS's
// NConds): a wye's phases and its neutral; a delta's phases, or two for a
// single-phase delta (line to line).
int ConductorCount(bool delta, int phases) { return delta ? (phases == 1 ? 2 : phases) : phases + 1; }

double MetresPer(const Command& cmd, const std::string& unit) {
  const std::string u = Lower(unit);
  if (u == "none") return 0.0;
  if (u == "mi") return 1609.344;
  if (u == "kft") return 304.8;
  if (u == "km") return 1000.0;
  if (u == "m") return 1.0;
  if (u == "ft") return 0.3048;
  if (u == "in") return 0.0254;
  if (u == "cm") return 0.01;
  if (u == "mm") return 0.001;
  Fail(cmd, "unknown length unit '" + unit + "' (none, mi, kft, km, m, ft, in, cm, mm)");
}

// Series and shunt values per unit length: sequence or matrix.
struct Impedance {
  int nphases = 3;
  Complex z1{0.058, 0.1206}, z0{0.1784, 0.4047};  // OpenDSS's defaults, ohm per unit length
  double c1 = 3.4, c0 = 1.6;                      // nF per unit length
  bool matrix = false;
  std::vector<std::vector<double>> r, x, c;
  std::string units = "none";
  std::optional<double> base_frequency;

  // The n x n series impedance and shunt capacitance (nF) per unit length.
  void Matrices(const Command& cmd, int n, Eigen::MatrixXcd& z, Eigen::MatrixXd& cap) const {
    z = Eigen::MatrixXcd::Zero(n, n);
    cap = Eigen::MatrixXd::Zero(n, n);
    if (matrix) {
      const auto fits = [n](const std::vector<std::vector<double>>& m) {
        return m.empty() || static_cast<int>(m.size()) == n;
      };
      if (!fits(r) || !fits(x) || !fits(c) || r.empty() || x.empty())
        Fail(cmd, "rmatrix, xmatrix (and cmatrix) must be " + std::to_string(n) + " x " + std::to_string(n));
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          z(i, j) = Complex(r[i][j], x[i][j]);
          if (!c.empty()) cap(i, j) = c[i][j];
        }
      }
      return;
    }
    const Complex zs = (2.0 * z1 + z0) / 3.0, zm = (z0 - z1) / 3.0;
    const double cs = (2.0 * c1 + c0) / 3.0, cm = (c0 - c1) / 3.0;
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        z(i, j) = i == j ? zs : zm;
        cap(i, j) = i == j ? cs : cm;
      }
    }
  }
};

// Reads the impedance properties shared by LineCode and Line; false if `p` is not one.
bool ImpedanceProperty(const Command& cmd, const Property& p, Impedance& z) {
  const std::string& k = p.name;
  const auto sequence = [&](auto set) {
    set(dss::Number(cmd, p));
    z.matrix = false;
  };
  if (k == "r1") {
    sequence([&](double v) { z.z1.real(v); });
  } else if (k == "x1") {
    sequence([&](double v) { z.z1.imag(v); });
  } else if (k == "r0") {
    sequence([&](double v) { z.z0.real(v); });
  } else if (k == "x0") {
    sequence([&](double v) { z.z0.imag(v); });
  } else if (k == "c1") {
    sequence([&](double v) { z.c1 = v; });
  } else if (k == "c0") {
    sequence([&](double v) { z.c0 = v; });
  } else if (k == "rmatrix" || k == "xmatrix" || k == "cmatrix") {
    (k == "rmatrix" ? z.r : k == "xmatrix" ? z.x : z.c) = dss::Matrix(cmd, p);
    z.matrix = true;
  } else if (k == "units") {
    MetresPer(cmd, p.value);  // checks it
    z.units = Lower(p.value);
  } else if (k == "basefreq") {
    z.base_frequency = dss::Number(cmd, p);
  } else {
    return false;
  }
  return true;
}

struct LineCodeState {
  Impedance z;
  Command where;
};

struct LineState {
  Command where;
  BusSpec bus1, bus2;
  std::string linecode;
  Impedance own;  // used without a linecode
  bool own_given = false;
  double length = 1.0;
  std::string units = "none";
  int phases = 3;
  bool phases_given = false;
  bool enabled = true;
};

struct LoadState {
  Command where;
  BusSpec bus1;
  int phases = 3;
  bool delta = false;
  double kv = 12.47, kw = 10.0, kvar = 5.0, pf = 0.88;
  bool pf_last = false;
  int model = 1;
  double vminpu = 0.95, vmaxpu = 1.05, cvrwatts = 1.0, cvrvars = 2.0;
};

struct CapacitorState {
  Command where;
  BusSpec bus1;
  int phases = 3;
  bool delta = false;
  double kvar = 1200.0, kv = 12.47;
  bool enabled = true;
};

struct WindingState {
  BusSpec bus;
  bool delta = false;
  double kv = 12.47, kva = 1000.0, r = 0.2, tap = 1.0;
};

struct TransformerState {
  Command where;
  int phases = 3, windings = 2, active = 0;
  double xhl = 7.0, ppm = 1.0;
  WindingState w[2];
};

struct RegControlState {
  Command where;
  std::string transformer;
  int winding = 1;
  double vreg = 120.0, band = 3.0, ptratio = 60.0, ctprim = 300.0, r = 0.0, x = 0.0;
  int maxtapchange = 16;
};

struct SourceState {
  Command where;
  BusSpec bus1;
  double basekv = 115.0, pu = 1.0, angle = 0.0, mvasc3 = 2000.0, mvasc1 = 2100.0, x1r1 = 4.0, x0r0 = 3.0;
  Complex z1, z0;
  bool z_given = false;  // R1 X1 R0 X0 given after (or without) MVAsc
  bool defined = false;
};

bool IsConn(const std::string& v, const Command& cmd) {
  const std::string c = Lower(v);
  if (c == "wye" || c == "y" || c == "ln") return false;
  if (c == "delta" || c == "d" || c == "ll") return true;
  Fail(cmd, "conn must be wye or delta, got '" + v + "'");
}

int IntegerOf(const Command& cmd, const Property& p, int lo, int hi) {
  const double v = dss::Number(cmd, p);
  if (v != std::floor(v) || v < lo || v > hi)
    Fail(cmd, p.name + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                  "], got " + p.value);
  return static_cast<int>(v);
}

double Positive(const Command& cmd, const Property& p) {
  const double v = dss::Number(cmd, p);
  if (!(v > 0.0)) Fail(cmd, p.name + " must be > 0, got " + p.value);
  return v;
}

class Builder {
 public:
  OpenDssCircuit Run(const std::vector<Command>& commands) {
    for (const Command& cmd : commands) Apply(cmd);
    return Assemble();
  }

 private:
  SourceState source_;
  std::map<std::string, LineCodeState> linecodes_;
  std::vector<std::string> order_linecodes_, order_lines_, order_loads_, order_caps_, order_transformers_,
      order_regs_;
  std::map<std::string, LineState> lines_;
  std::map<std::string, LoadState> loads_;
  std::map<std::string, CapacitorState> caps_;
  std::map<std::string, TransformerState> transformers_;
  std::map<std::string, RegControlState> regs_;
  OpenDssCircuit out_;
  std::string circuit_name_;

  static void Skip(const Command& cmd, std::vector<std::string>& skipped, const std::string& what) {
    skipped.push_back(cmd.file + ":" + std::to_string(cmd.line) + " " + what);
  }

  void Apply(const Command& cmd) {
    const std::string& v = cmd.verb;
    if (v == "clear") {
      *this = Builder();
      return;
    }
    if (v == "new" || v == "edit") return Element(cmd, v == "new");
    if (v == "set") return Set(cmd);
    if (v == "calcvoltagebases" || v == "solve") return;  // the consumer solves
    static const char* const kHarmless[] = {"buscoords", "show",    "export",      "plot",
                                            "visualize", "summary", "makebuslist", "interpolate",
                                            "sample",    "reset",   "closedi",     "totals"};
    for (const char* h : kHarmless) {
      if (v == h) return Skip(cmd, out_.skipped, v);
    }
    Fail(cmd, "the command '" + v +
                  "' is not supported (supported: clear, new, edit, set, calcvoltagebases, "
                  "solve; buscoords, show, export, plot and the like are skipped)");
  }

  void Set(const Command& cmd) {
    for (const Property& p : cmd.properties) {
      const std::string& k = p.name;
      if (k == "voltagebases") {
        out_.voltage_bases = dss::Numbers(cmd, p);
        for (const double b : out_.voltage_bases) {
          if (!(b > 0.0)) Fail(cmd, "voltagebases must be > 0");
        }
      } else if (k == "controlmode") {
        const std::string m = Lower(p.value);
        if (m == "off")
          out_.regulate = false;
        else if (m == "static")
          out_.regulate = true;
        else
          Fail(cmd, "controlmode " + p.value + " is not supported (static or off)");
      } else if (k == "maxcontroliter") {
        out_.max_control_iterations = IntegerOf(cmd, p, 1, 1000);
      } else if (k == "maxiterations" || k == "maxiter") {
        out_.max_iterations = IntegerOf(cmd, p, 1, 1000);
      } else if (k == "tolerance" || k == "defaultbasefrequency" || k == "defaultbasefreq") {
        Positive(cmd, p);  // our Newton has its own tolerance; 60 Hz data stay 60 Hz data
        if (k != "tolerance" && dss::Number(cmd, p) != 60.0) out_.network.frequency_hz = dss::Number(cmd, p);
      } else if (k == "marktransformers" || k == "markcapacitors" || k == "markregulators") {
        Skip(cmd, out_.skipped, "set " + k);
      } else {
        Fail(cmd, "Set " + k + " is not supported");
      }
    }
  }

  template <typename State>
  State& Object(std::map<std::string, State>& table, std::vector<std::string>& order, const Command& cmd,
                bool create, const std::string& kind) {
    auto it = table.find(cmd.object_name);
    if (it == table.end()) {
      if (!create) Fail(cmd, "edit of " + kind + " " + cmd.object_name + ", which is not defined");
      order.push_back(cmd.object_name);
      it = table.emplace(cmd.object_name, State{}).first;
    }
    it->second.where = cmd;
    return it->second;
  }

  template <typename State>
  void Like(std::map<std::string, State>& table, const Command& cmd, const Property& p, State& target) {
    const auto it = table.find(Lower(p.value));
    if (it == table.end()) Fail(cmd, "like=" + p.value + ": no such element defined before");
    const Command where = target.where;
    target = it->second;
    target.where = where;
  }

  void Element(const Command& cmd, bool create) {
    const std::string& c = cmd.object_class;
    if (c == "circuit" || c == "vsource") return Source(cmd, create);
    if (c == "linecode") return LineCode(cmd, create);
    if (c == "line") return Line(cmd, create);
    if (c == "load") return Load(cmd, create);
    if (c == "capacitor") return Capacitor(cmd, create);
    if (c == "transformer") return Transformer(cmd, create);
    if (c == "regcontrol") return RegControl(cmd, create);
    if (c == "energymeter" || c == "monitor") return Skip(cmd, out_.skipped, c + "." + cmd.object_name);
    Fail(cmd, "the element class '" + c +
                  "' is not supported (circuit, vsource, linecode, line, load, "
                  "capacitor, transformer, regcontrol; energymeter and monitor are skipped)");
  }

  void Source(const Command& cmd, bool create) {
    if (cmd.object_class == "vsource" && cmd.object_name != "source")
      Fail(cmd, "only the circuit's own source (Vsource.source) is supported");
    if (cmd.object_class == "circuit") {
      if (create) source_ = SourceState{};
      circuit_name_ = cmd.object_name;
    }
    source_.where = cmd;
    source_.defined = true;
    for (const Property& p : cmd.properties) {
      const std::string& k = p.name;
      if (k == "bus1")
        source_.bus1 = ParseBus(cmd, p.value);
      else if (k == "basekv")
        source_.basekv = Positive(cmd, p);
      else if (k == "pu")
        source_.pu = Positive(cmd, p);
      else if (k == "angle")
        source_.angle = dss::Number(cmd, p);
      else if (k == "mvasc3")
        source_.mvasc3 = Positive(cmd, p), source_.z_given = false;
      else if (k == "mvasc1")
        source_.mvasc1 = Positive(cmd, p), source_.z_given = false;
      else if (k == "x1r1")
        source_.x1r1 = Positive(cmd, p);
      else if (k == "x0r0")
        source_.x0r0 = Positive(cmd, p);
      else if (k == "r1")
        source_.z1.real(dss::Number(cmd, p)), source_.z_given = true;
      else if (k == "x1")
        source_.z1.imag(dss::Number(cmd, p)), source_.z_given = true;
      else if (k == "r0")
        source_.z0.real(dss::Number(cmd, p)), source_.z_given = true;
      else if (k == "x0")
        source_.z0.imag(dss::Number(cmd, p)), source_.z_given = true;
      else if (k == "phases") {
        if (IntegerOf(cmd, p, 1, 3) != 3) Fail(cmd, "only a three-phase source is supported");
      } else if (k == "frequency" || k == "basefreq")
        out_.network.frequency_hz = Positive(cmd, p);
      else
        Fail(cmd, "property '" + k + "' of the source is not supported");
    }
  }

  void LineCode(const Command& cmd, bool create) {
    LineCodeState& s = Object(linecodes_, order_linecodes_, cmd, create, "linecode");
    for (const Property& p : cmd.properties) {
      if (p.name == "nphases")
        s.z.nphases = IntegerOf(cmd, p, 1, 16);
      else if (p.name == "like")
        Like(linecodes_, cmd, p, s);
      else if (!ImpedanceProperty(cmd, p, s.z))
        Fail(cmd, "property '" + p.name + "' of a linecode is not supported");
    }
  }

  void Line(const Command& cmd, bool create) {
    LineState& s = Object(lines_, order_lines_, cmd, create, "line");
    for (const Property& p : cmd.properties) {
      const std::string& k = p.name;
      if (k == "bus1")
        s.bus1 = ParseBus(cmd, p.value);
      else if (k == "bus2")
        s.bus2 = ParseBus(cmd, p.value);
      else if (k == "linecode")
        s.linecode = Lower(p.value), s.own_given = false;
      else if (k == "length")
        s.length = dss::Number(cmd, p);
      else if (k == "units")
        s.units = Lower(p.value), MetresPer(cmd, p.value);
      else if (k == "phases")
        s.phases = IntegerOf(cmd, p, 1, 16), s.phases_given = true;
      else if (k == "enabled")
        s.enabled = dss::Bool(cmd, p);
      else if (k == "like")
        Like(lines_, cmd, p, s);
      else if (k == "switch") {
        if (dss::Bool(cmd, p)) {  // OpenDSS: a 1-ohm line of 0.001 length units
          s.own = Impedance{};
          s.own.z1 = s.own.z0 = Complex(1.0, 1.0);
          s.own.c1 = 1.1;
          s.own.c0 = 1.0;
          s.own_given = true;
          s.linecode.clear();
          s.length = 0.001;
          s.units = "none";
        }
      } else if (ImpedanceProperty(cmd, p, s.own)) {
        s.own_given = true;
        if (k == "units") s.units = s.own.units;
      } else {
        Fail(cmd, "property '" + k + "' of a line is not supported");
      }
    }
  }

  void Load(const Command& cmd, bool create) {
    LoadState& s = Object(loads_, order_loads_, cmd, create, "load");
    for (const Property& p : cmd.properties) {
      const std::string& k = p.name;
      if (k == "bus1")
        s.bus1 = ParseBus(cmd, p.value);
      else if (k == "phases")
        s.phases = IntegerOf(cmd, p, 1, 3);
      else if (k == "conn")
        s.delta = IsConn(p.value, cmd);
      else if (k == "kv")
        s.kv = Positive(cmd, p);
      else if (k == "kw")
        s.kw = dss::Number(cmd, p);
      else if (k == "kvar")
        s.kvar = dss::Number(cmd, p), s.pf_last = false;
      else if (k == "pf")
        s.pf = dss::Number(cmd, p), s.pf_last = true;
      else if (k == "model") {
        s.model = IntegerOf(cmd, p, 1, 8);
        if (s.model != 1 && s.model != 2 && s.model != 4 && s.model != 5)
          Fail(cmd, "load model " + p.value + " is not supported (1, 2, 4, 5)");
      } else if (k == "vminpu")
        s.vminpu = dss::Number(cmd, p);
      else if (k == "vmaxpu")
        s.vmaxpu = dss::Number(cmd, p);
      else if (k == "cvrwatts")
        s.cvrwatts = dss::Number(cmd, p);
      else if (k == "cvrvars")
        s.cvrvars = dss::Number(cmd, p);
      else if (k == "like")
        Like(loads_, cmd, p, s);
      else if (k == "daily" || k == "yearly" || k == "duty" || k == "status" || k == "class" ||
               k == "xfkva" || k == "allocationfactor") {
        continue;  // shapes and allocation: a power flow is one instant at the given kW
      } else {
        Fail(cmd, "property '" + k + "' of a load is not supported");
      }
    }
  }

  void Capacitor(const Command& cmd, bool create) {
    CapacitorState& s = Object(caps_, order_caps_, cmd, create, "capacitor");
    for (const Property& p : cmd.properties) {
      const std::string& k = p.name;
      if (k == "bus1")
        s.bus1 = ParseBus(cmd, p.value);
      else if (k == "bus2") {
        const BusSpec b = ParseBus(cmd, p.value);
        if (b.name != s.bus1.name ||
            std::any_of(b.conductors.begin(), b.conductors.end(), [](int n) { return n != 0; }))
          Fail(cmd, "a capacitor between two buses (bus2) is not supported");
      } else if (k == "phases")
        s.phases = IntegerOf(cmd, p, 1, 3);
      else if (k == "kvar")
        s.kvar = dss::Number(cmd, p);
      else if (k == "kv")
        s.kv = Positive(cmd, p);
      else if (k == "conn")
        s.delta = IsConn(p.value, cmd);
      else if (k == "enabled")
        s.enabled = dss::Bool(cmd, p);
      else if (k == "like")
        Like(caps_, cmd, p, s);
      else
        Fail(cmd, "property '" + k + "' of a capacitor is not supported");
    }
  }

  void Transformer(const Command& cmd, bool create) {
    TransformerState& s = Object(transformers_, order_transformers_, cmd, create, "transformer");
    const auto each = [&](const Property& p, auto set) {
      const std::vector<std::string> v = dss::Strings(cmd, p);
      if (static_cast<int>(v.size()) != s.windings)
        Fail(cmd,
             p.name + " needs " + std::to_string(s.windings) + " values, got " + std::to_string(v.size()));
      for (int w = 0; w < s.windings; ++w) set(s.w[w], v[w]);
    };
    const auto each_number = [&](const Property& p, auto set) {
      const std::vector<double> v = dss::Numbers(cmd, p);
      if (static_cast<int>(v.size()) != s.windings)
        Fail(cmd,
             p.name + " needs " + std::to_string(s.windings) + " values, got " + std::to_string(v.size()));
      for (int w = 0; w < s.windings; ++w) set(s.w[w], v[w]);
    };
    for (const Property& p : cmd.properties) {
      const std::string& k = p.name;
      WindingState& w = s.w[s.active];
      if (k == "phases")
        s.phases = IntegerOf(cmd, p, 1, 3);
      else if (k == "windings") {
        if (IntegerOf(cmd, p, 2, 3) != 2) Fail(cmd, "only two-winding transformers are supported");
      } else if (k == "wdg")
        s.active = IntegerOf(cmd, p, 1, 2) - 1;
      else if (k == "bus")
        w.bus = ParseBus(cmd, p.value);
      else if (k == "conn")
        w.delta = IsConn(p.value, cmd);
      else if (k == "kv")
        w.kv = Positive(cmd, p);
      else if (k == "kva")
        w.kva = Positive(cmd, p);
      else if (k == "%r")
        w.r = dss::Number(cmd, p);
      else if (k == "tap")
        w.tap = Positive(cmd, p);
      else if (k == "buses")
        each(p, [&](WindingState& x, const std::string& v) { x.bus = ParseBus(cmd, v); });
      else if (k == "conns")
        each(p, [&](WindingState& x, const std::string& v) { x.delta = IsConn(v, cmd); });
      else if (k == "kvs")
        each_number(p, [](WindingState& x, double v) { x.kv = v; });
      else if (k == "kvas")
        each_number(p, [](WindingState& x, double v) { x.kva = v; });
      else if (k == "%rs")
        each_number(p, [](WindingState& x, double v) { x.r = v; });
      else if (k == "taps")
        each_number(p, [](WindingState& x, double v) { x.tap = v; });
      else if (k == "xhl" || k == "x12")
        s.xhl = dss::Number(cmd, p);
      else if (k == "%loadloss")
        s.w[0].r = s.w[1].r = dss::Number(cmd, p) / 2.0;
      else if (k == "ppm_antifloat" || k == "ppm")
        s.ppm = dss::Number(cmd, p);
      else if (k == "xht" || k == "xlt" || k == "x13" || k == "x23" || k == "bank" || k == "sub" ||
               k == "maxtap" || k == "mintap" || k == "numtaps") {
        continue;  // third-winding reactances, names and tap ranges: no effect on two windings at given taps
      } else if (k == "%imag" || k == "%noloadloss") {
        if (dss::Number(cmd, p) != 0.0) Fail(cmd, k + ": magnetising branches are not supported");
      } else if (k == "like")
        Like(transformers_, cmd, p, s);
      else
        Fail(cmd, "property '" + k + "' of a transformer is not supported");
    }
  }

  void RegControl(const Command& cmd, bool create) {
    RegControlState& s = Object(regs_, order_regs_, cmd, create, "regcontrol");
    for (const Property& p : cmd.properties) {
      const std::string& k = p.name;
      if (k == "transformer")
        s.transformer = Lower(p.value);
      else if (k == "winding")
        s.winding = IntegerOf(cmd, p, 1, 2);
      else if (k == "vreg")
        s.vreg = Positive(cmd, p);
      else if (k == "band")
        s.band = Positive(cmd, p);
      else if (k == "ptratio")
        s.ptratio = Positive(cmd, p);
      else if (k == "ctprim")
        s.ctprim = Positive(cmd, p);
      else if (k == "r")
        s.r = dss::Number(cmd, p);
      else if (k == "x")
        s.x = dss::Number(cmd, p);
      else if (k == "maxtapchange")
        s.maxtapchange = IntegerOf(cmd, p, 0, 1000);
      else if (k == "like")
        Like(regs_, cmd, p, s);
      else if (k == "delay" || k == "tapdelay")
        continue;  // time: static control has none
      else
        Fail(cmd, "property '" + k + "' of a regcontrol is not supported");
    }
  }

  int Bus(MultiphaseNetwork& net, const std::string& name) {
    const int found = net.FindBus(name);
    if (found >= 0) return found;
    net.bus_names.push_back(name);
    return net.BusCount() - 1;
  }

  OpenDssCircuit Assemble() {
    MultiphaseNetwork& net = out_.network;
    net.name = circuit_name_.empty() ? "opendss" : circuit_name_;
    if (!source_.defined) throw InputError("the script defines no circuit (New Circuit.name ...)");
    const Command& sc = source_.where;
    // The source.
    MpSource& src = net.source;
    const BusSpec bus1 = source_.bus1.given ? source_.bus1 : BusSpec{"sourcebus", {}, true};
    src.terminal = {Bus(net, bus1.name), Conductors(bus1, 3, 3)};
    src.kv_ll = source_.basekv;
    src.pu = source_.pu;
    src.angle_deg = source_.angle;
    Complex z1 = source_.z1, z0 = source_.z0;
    if (!source_.z_given) {  // OpenDSS's Vsource from the short-circuit levels
      const double kv2 = source_.basekv * source_.basekv;
      const double x1 = kv2 / source_.mvasc3 / std::sqrt(1.0 + 1.0 / (source_.x1r1 * source_.x1r1));
      const double r1 = x1 / source_.x1r1;
      const double a = 1.0 + 1.0 / (source_.x0r0 * source_.x0r0);
      const double b = 4.0 * (r1 / source_.x0r0 + x1);
      const double c = 4.0 * (r1 * r1 + x1 * x1) - std::pow(3.0 * kv2 / source_.mvasc1, 2);
      const double x0 = (-b + std::sqrt(b * b - 4.0 * a * c)) / (2.0 * a);
      if (!(x0 > 0.0)) Fail(sc, "MVAsc1 too large for MVAsc3 (no zero-sequence impedance fits)");
      z1 = Complex(r1, x1);
      z0 = Complex(x0 / source_.x0r0, x0);
    }
    const Complex zs = (2.0 * z1 + z0) / 3.0, zm = (z0 - z1) / 3.0;
    src.z_ohm << zs, zm, zm, zm, zs, zm, zm, zm, zs;

    const double omega = 2.0 * kPi * net.frequency_hz;
    for (const std::string& name : order_lines_) {
      const LineState& s = lines_.at(name);
      const Command& cmd = s.where;
      if (!s.bus1.given || !s.bus2.given) Fail(cmd, "a line needs bus1 and bus2");
      Impedance z = s.own;
      if (!s.linecode.empty()) {
        const auto it = linecodes_.find(s.linecode);
        if (it == linecodes_.end()) Fail(cmd, "linecode " + s.linecode + " is not defined");
        z = it->second.z;
      }
      const int phases = !s.linecode.empty() ? z.nphases : s.phases;
      Eigen::MatrixXcd zm_per;
      Eigen::MatrixXd c_per;
      z.Matrices(cmd, phases, zm_per, c_per);
      const double lu = MetresPer(cmd, s.units), zu = MetresPer(cmd, z.units);
      const double factor = lu > 0.0 && zu > 0.0 ? lu / zu : 1.0;  // "none" on either side: the same unit
      MpLine line;
      line.name = name;
      line.from = {Bus(net, s.bus1.name), Conductors(s.bus1, phases, phases)};
      line.to = {Bus(net, s.bus2.name), Conductors(s.bus2, phases, phases)};
      line.z_ohm = zm_per * (s.length * factor);
      line.y_shunt = (Complex(0.0, omega * 1e-9) * c_per.cast<Complex>()) * (s.length * factor);
      line.in_service = s.enabled;
      if (!line.z_ohm.allFinite()) Fail(cmd, "a non-finite impedance");
      net.lines.push_back(std::move(line));
    }
    for (const std::string& name : order_transformers_) {
      const TransformerState& s = transformers_.at(name);
      MpTransformer t;
      t.name = name;
      t.phases = s.phases;
      t.xhl_percent = s.xhl;
      t.ppm_antifloat = s.ppm;
      for (int w = 0; w < 2; ++w) {
        const WindingState& ws = s.w[w];
        if (!ws.bus.given) Fail(s.where, "winding " + std::to_string(w + 1) + " has no bus");
        const int count = ConductorCount(ws.delta, s.phases);
        BusSpec bus = ws.bus;
        std::vector<int> conductors = Conductors(bus, count, s.phases);
        if (ws.delta && s.phases == 1 && conductors[0] == conductors[1])
          Fail(s.where, "a single-phase delta winding across one node (" + bus.name + ")");
        t.windings[w] = {{Bus(net, bus.name), conductors}, ws.delta, ws.kv, ws.kva, ws.r, ws.tap};
      }
      net.transformers.push_back(t);
    }
    for (const std::string& name : order_regs_) {
      const RegControlState& s = regs_.at(name);
      const auto it = std::find(order_transformers_.begin(), order_transformers_.end(), s.transformer);
      if (it == order_transformers_.end()) Fail(s.where, "transformer " + s.transformer + " is not defined");
      MpRegulator r;
      r.name = name;
      r.transformer = static_cast<int>(it - order_transformers_.begin());
      r.winding = s.winding - 1;
      r.vreg = s.vreg;
      r.band = s.band;
      r.ptratio = s.ptratio;
      r.ctprim = s.ctprim;
      r.r = s.r;
      r.x = s.x;
      r.max_tap_change = s.maxtapchange;
      net.regulators.push_back(r);
    }
    for (const std::string& name : order_loads_) {
      const LoadState& s = loads_.at(name);
      if (!s.bus1.given) Fail(s.where, "a load needs bus1");
      MpLoad l;
      l.name = name;
      l.phases = s.phases;
      l.delta = s.delta;
      const int count = ConductorCount(s.delta, s.phases);
      // Conductors past the phases default to ground (OpenDSS's rule): a
      // single-phase delta load on "832.1" is across node 1 and ground, at
      // its line-to-line rating.
      l.terminal = {Bus(net, s.bus1.name), Conductors(s.bus1, count, s.phases)};
      if (s.delta && s.phases == 1 && l.terminal.conductors[0] == l.terminal.conductors[1])
        Fail(s.where, "a single-phase delta load across one node (" + s.bus1.name + ")");
      l.kw = s.kw;
      l.kvar = s.pf_last ? s.kw * std::tan(std::acos(std::clamp(std::fabs(s.pf), 0.0, 1.0))) *
                               (s.pf < 0 ? -1.0 : 1.0)
                         : s.kvar;
      l.kv = s.kv;
      l.model = static_cast<MpLoadModel>(s.model);
      l.vmin_pu = s.vminpu;
      l.vmax_pu = s.vmaxpu;
      l.cvr_watts = s.cvrwatts;
      l.cvr_vars = s.cvrvars;
      net.loads.push_back(l);
    }
    for (const std::string& name : order_caps_) {
      const CapacitorState& s = caps_.at(name);
      if (!s.bus1.given) Fail(s.where, "a capacitor needs bus1");
      MpCapacitor c;
      c.name = name;
      c.phases = s.phases;
      c.delta = s.delta;
      const int count = ConductorCount(s.delta, s.phases);
      c.terminal = {Bus(net, s.bus1.name), Conductors(s.bus1, count, s.phases)};
      c.kvar = s.kvar;
      c.kv = s.kv;
      c.in_service = s.enabled;
      net.capacitors.push_back(c);
    }
    AssignVoltageBases(net, out_.voltage_bases);
    if (net.regulators.empty()) out_.regulate = false;
    return std::move(out_);
  }
};

}  // namespace

MultiphasePowerFlowOptions OpenDssCircuit::PowerFlowOptions() const {
  MultiphasePowerFlowOptions o;
  o.regulate = regulate && !network.regulators.empty();
  o.max_control_iterations = max_control_iterations;
  return o;
}

OpenDssCircuit ReadOpenDss(const std::string& path) { return Builder().Run(dss::ReadScript(path)); }

std::vector<std::string> BuiltinThreePhaseNames() {
  std::vector<std::string> names;
  for (const detail::BuiltinScript& s : detail::BuiltinScripts()) names.push_back(s.name);
  return names;
}

OpenDssCircuit BuiltinOpenDss(const std::string& name) {
  for (const detail::BuiltinScript& s : detail::BuiltinScripts()) {
    if (s.name == name) return Builder().Run(dss::ReadScriptFiles(s.files, s.master));
  }
  std::string known;
  for (const std::string& n : BuiltinThreePhaseNames()) known += (known.empty() ? "" : ", ") + n;
  throw InputError("no built-in three-phase feeder '" + name + "' (" + known + ")");
}

OpenDssCircuit ReadOpenDssText(const std::string& text, const std::string& source_name,
                               const std::string& directory) {
  return Builder().Run(dss::ReadScriptText(text, source_name, directory));
}

}  // namespace vvc::grid
