// OpenDSS scripts as multiphase networks (grid/multiphase.h).
//
// The subset the IEEE 13, 34, 37 and 123-node test feeders use, read as
// OpenDSS reads it (its defaults included):
//  - commands: Clear, New, Edit, Class.name.property=value, `~`/More
//    continuations, Redirect/Compile (grid/src/opendss_script.h), Set
//    VoltageBases / ControlMode (static or off) / MaxControlIter /
//    MaxIterations / Tolerance / DefaultBaseFrequency, CalcVoltageBases,
//    Solve; BusCoords, Show, Export, Plot and the like, and Set
//    MarkTransformers, change nothing in a power flow and are skipped (each
//    named in `skipped`);
//  - Circuit/Vsource (basekv, pu, angle, MVAsc3/MVAsc1 with X1R1/X0R0, or
//    R1 X1 R0 X0 in ohms; bus1), LineCode (nphases, R/X/C matrices or
//    sequence values, units, basefreq), Line (bus1, bus2, linecode, length,
//    units, phases, sequence or matrix values of its own, switch, enabled),
//    Load (bus1, phases, conn, model 1/2/4/5, kV, kW with kvar or pf,
//    vminpu/vmaxpu, cvrwatts/cvrvars; daily/yearly/duty shapes skipped: a
//    power flow is one instant), Transformer (two windings: phases, wdg/bus/
//    conn/kv/kva/%r/tap or their arrays buses/conns/kvs/kvas/%rs/taps, XHL,
//    %LoadLoss, ppm_antifloat; XHT/XLT ignored for two windings; bank, sub
//    skipped), RegControl (transformer, winding, vreg, band, ptratio, ctprim,
//    R, X, maxtapchange; delay skipped: static control), Capacitor (bus1,
//    phases, kvar, kV, conn), EnergyMeter (skipped: it measures), and
//    `like=` on each of them.
// Anything else (another class or command, a property a class does not
// have here, three-winding transformers, magnetising branches, a capacitor
// between two buses) is a core::InputError naming the file, the line and
// the element: nothing is dropped silently.
#pragma once

#include <string>
#include <vector>

#include "vvc/grid/multiphase.h"

namespace vvc::grid {

struct OpenDssCircuit {
  MultiphaseNetwork network;          // voltage bases assigned
  std::vector<double> voltage_bases;  // Set VoltageBases, kV line-to-line
  // The script's solution settings: regulators under control unless
  // ControlMode=off, and OpenDSS's iteration limits.
  bool regulate = true;
  int max_control_iterations = 10;
  int max_iterations = 15;
  std::vector<std::string> skipped;  // "<file>:<line> buscoords": what was read and skipped
  // The power flow options these settings give (regulate only with regulators).
  MultiphasePowerFlowOptions PowerFlowOptions() const;
};

// The built-in three-phase feeders: the IEEE 13, 34, 37 and 123-node test
// feeders' published scripts (tests/data/opendss, EPRI's, compiled into the
// library), read as ReadOpenDss reads them: "ieee13" (IEEE13Nodeckt.dss),
// "ieee34" (ieee34Mod1.dss), "ieee37" (ieee37.dss), "ieee123"
// (IEEE123Master.dss), each with its regulators under the script's control.
std::vector<std::string> BuiltinThreePhaseNames();
// Throws core::InputError naming the known feeders.
OpenDssCircuit BuiltinOpenDss(const std::string& name);

// Reads an OpenDSS script (and what it redirects). Throws core::InputError
// naming file, line and element; core::IoError when a file cannot be read.
OpenDssCircuit ReadOpenDss(const std::string& path);
// The same from text; Redirect and Compile are relative to `directory`.
OpenDssCircuit ReadOpenDssText(const std::string& text, const std::string& source_name,
                               const std::string& directory);

}  // namespace vvc::grid
