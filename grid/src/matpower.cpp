#include "vvc/grid/matpower.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <sstream>
#include <vector>

#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"

namespace vvc::grid {
namespace {

using core::InputError;
using core::Located;

struct Row {
  int line = 0;
  std::vector<double> values;
};

struct Matrix {
  int line = 0;  // line of "mpc.<name> = ["
  std::vector<Row> rows;
};

// Minimum columns MATPOWER requires for each matrix we read.
constexpr int kBusColumns = 13;
constexpr int kGenColumns = 10;
constexpr int kBranchColumns = 11;
constexpr int kGencostMinColumns = 4;

std::string Trim(const std::string& s) {
  const auto begin = s.find_first_not_of(" \t\r\n");
  if (begin == std::string::npos) return "";
  const auto end = s.find_last_not_of(" \t\r\n");
  return s.substr(begin, end - begin + 1);
}

// Removes a trailing % comment, ignoring % inside single-quoted strings.
std::string StripComment(const std::string& line) {
  bool in_string = false;
  for (size_t i = 0; i < line.size(); ++i) {
    if (line[i] == '\'') in_string = !in_string;
    if (line[i] == '%' && !in_string) return line.substr(0, i);
  }
  return line;
}

double ParseNumber(const std::string& token, const std::string& source, int line, const std::string& matrix) {
  if (token == "Inf" || token == "inf" || token == "+Inf") return HUGE_VAL;
  if (token == "-Inf" || token == "-inf") return -HUGE_VAL;
  if (token == "NaN" || token == "nan") {
    throw InputError(Located(source, line, "NaN in mpc." + matrix));
  }
  // Decimal numbers only (strtod would take hexadecimal ones too).
  if (token.find_first_not_of("0123456789+-.eE") != std::string::npos) {
    throw InputError(Located(source, line, "'" + token + "' is not a decimal number in mpc." + matrix));
  }
  const char* begin = token.c_str();
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(begin, &end);
  if (end == begin || *end != '\0' || errno == ERANGE) {
    throw InputError(Located(source, line, "'" + token + "' is not a number in mpc." + matrix));
  }
  if (std::isnan(value)) throw InputError(Located(source, line, "NaN in mpc." + matrix));
  return value;
}

// Splits the body of a matrix row into numbers (whitespace or comma separated).
std::vector<double> ParseRow(const std::string& text, const std::string& source, int line,
                             const std::string& matrix) {
  std::string cleaned = text;
  for (char& c : cleaned) {
    if (c == ',' || c == '\t') c = ' ';
  }
  std::istringstream in(cleaned);
  std::vector<double> values;
  std::string token;
  while (in >> token) values.push_back(ParseNumber(token, source, line, matrix));
  return values;
}

struct ParsedFile {
  std::optional<double> base_mva;
  int base_mva_line = 0;
  std::map<std::string, Matrix> matrices;
};

ParsedFile Tokenise(const std::string& text, const std::string& source) {
  ParsedFile parsed;
  std::istringstream in(text);
  std::string raw;
  int line_no = 0;
  std::string open_matrix;  // name of the matrix being read, empty if none
  bool skipping_cell = false;
  int cell_line = 0;
  while (std::getline(in, raw)) {
    ++line_no;
    std::string line = Trim(StripComment(raw));
    if (line.empty()) continue;
    if (skipping_cell) {  // a cell array such as mpc.bus_name = { ... };
      if (line.find('}') != std::string::npos) skipping_cell = false;
      continue;
    }
    if (!open_matrix.empty()) {
      Matrix& m = parsed.matrices[open_matrix];
      if (line.rfind("mpc.", 0) == 0) {
        throw InputError(Located(
            source, m.line,
            "mpc." + open_matrix + " is not closed with '];' before line " + std::to_string(line_no)));
      }
      bool closes = false;
      const auto close = line.find(']');
      if (close != std::string::npos) {
        closes = true;
        line = line.substr(0, close);
      }
      // A physical line may hold several rows separated by ';'.
      std::stringstream rows(line);
      std::string piece;
      while (std::getline(rows, piece, ';')) {
        std::vector<double> values = ParseRow(piece, source, line_no, open_matrix);
        if (!values.empty()) m.rows.push_back({line_no, std::move(values)});
      }
      if (closes) open_matrix.clear();
      continue;
    }
    if (line.rfind("function", 0) == 0) continue;
    if (line.rfind("mpc.", 0) != 0) continue;  // other statements are ignored
    const auto eq = line.find('=');
    if (eq == std::string::npos) {
      throw InputError(Located(source, line_no, "expected 'mpc.<field> = ...'"));
    }
    const std::string field = Trim(line.substr(4, eq - 4));
    std::string value = Trim(line.substr(eq + 1));
    if (field == "version") {
      if (value.find("'2'") == std::string::npos) {
        throw InputError(
            Located(source, line_no, "only MATPOWER case format version '2' is supported, got " + value));
      }
    } else if (field == "baseMVA") {
      if (!value.empty() && value.back() == ';') value.pop_back();
      parsed.base_mva = ParseNumber(Trim(value), source, line_no, "baseMVA");
      parsed.base_mva_line = line_no;
    } else if (!value.empty() && value.front() == '[') {
      if (parsed.matrices.count(field)) {
        throw InputError(Located(source, line_no, "mpc." + field + " is defined twice"));
      }
      Matrix& m = parsed.matrices[field];
      m.line = line_no;
      std::string rest = value.substr(1);
      const auto close = rest.find(']');
      if (close != std::string::npos) {  // one-line matrix
        std::stringstream rows(rest.substr(0, close));
        std::string piece;
        while (std::getline(rows, piece, ';')) {
          std::vector<double> values = ParseRow(piece, source, line_no, field);
          if (!values.empty()) m.rows.push_back({line_no, std::move(values)});
        }
      } else {
        open_matrix = field;
        std::stringstream rows(rest);
        std::string piece;
        while (std::getline(rows, piece, ';')) {
          std::vector<double> values = ParseRow(piece, source, line_no, field);
          if (!values.empty()) m.rows.push_back({line_no, std::move(values)});
        }
      }
    } else if (!value.empty() && value.front() == '{') {
      if (value.find('}') == std::string::npos) {
        skipping_cell = true;
        cell_line = line_no;
      }
    }
  }
  if (!open_matrix.empty()) {
    throw InputError(Located(source, parsed.matrices[open_matrix].line,
                             "mpc." + open_matrix + " is not closed with '];' (file truncated?)"));
  }
  if (skipping_cell) {
    throw InputError(Located(source, cell_line, "cell array is not closed with '};' (file truncated?)"));
  }
  return parsed;
}

const Matrix& Require(const ParsedFile& parsed, const std::string& name, int min_columns,
                      const std::string& source) {
  auto it = parsed.matrices.find(name);
  if (it == parsed.matrices.end()) throw InputError(source + ": missing mpc." + name);
  const Matrix& m = it->second;
  if (m.rows.empty()) throw InputError(Located(source, m.line, "mpc." + name + " is empty"));
  const size_t width = m.rows.front().values.size();
  for (const Row& row : m.rows) {
    if (row.values.size() != width) {
      throw InputError(Located(source, row.line,
                               "mpc." + name + " row has " + std::to_string(row.values.size()) +
                                   " columns, the first row has " + std::to_string(width)));
    }
    if (static_cast<int>(row.values.size()) < min_columns) {
      throw InputError(Located(source, row.line,
                               "mpc." + name + " row has " + std::to_string(row.values.size()) +
                                   " columns, at least " + std::to_string(min_columns) + " required"));
    }
  }
  return m;
}

void RequireFinite(const Row& row, int first, int last, const std::string& source,
                   const std::string& matrix) {
  for (int c = first; c <= last && c < static_cast<int>(row.values.size()); ++c) {
    if (!std::isfinite(row.values[c])) {
      throw InputError(Located(source, row.line,
                               "mpc." + matrix + " column " + std::to_string(c + 1) + " must be finite"));
    }
  }
}

int AsInt(double v, const Row& row, const std::string& source, const std::string& what) {
  if (v != std::floor(v) || std::fabs(v) > 1e9) {
    throw InputError(Located(source, row.line, what + " must be an integer, got " + std::to_string(v)));
  }
  return static_cast<int>(v);
}

}  // namespace

Network ParseMatpowerCase(const std::string& text, const std::string& source) {
  if (text.find('\0') != std::string::npos) {
    throw InputError(source + ": holds NUL bytes: not a MATPOWER case (a text file)");
  }
  const ParsedFile parsed = Tokenise(text, source);
  if (!parsed.base_mva) throw InputError(source + ": missing mpc.baseMVA");
  Network net;
  {
    auto slash = source.find_last_of('/');
    std::string stem = slash == std::string::npos ? source : source.substr(slash + 1);
    if (stem.size() > 2 && stem.substr(stem.size() - 2) == ".m") stem.resize(stem.size() - 2);
    net.name = stem;
  }
  net.base_mva = *parsed.base_mva;
  if (!(net.base_mva > 0.0) || !std::isfinite(net.base_mva)) {
    throw InputError(Located(source, parsed.base_mva_line, "baseMVA must be positive and finite"));
  }

  const Matrix& bus = Require(parsed, "bus", kBusColumns, source);
  std::map<int, int> index_of_number;
  for (const Row& row : bus.rows) {
    RequireFinite(row, 0, 12, source, "bus");
    const auto& v = row.values;
    Bus b;
    b.number = AsInt(v[0], row, source, "bus number");
    if (b.number < 1) {
      throw InputError(Located(source, row.line,
                               "bus number must be a positive integer, got " + std::to_string(b.number)));
    }
    const int type = AsInt(v[1], row, source, "bus type");
    if (type < 1 || type > 4) {
      throw InputError(Located(source, row.line, "bus type must be 1..4, got " + std::to_string(type)));
    }
    if (type == static_cast<int>(BusType::kIsolated)) {
      throw InputError(Located(source, row.line,
                               "bus " + std::to_string(b.number) +
                                   " is isolated (type 4): vvc solves connected feeders only; remove the bus "
                                   "and its branches"));
    }
    b.type = static_cast<BusType>(type);
    b.pd_mw = v[2];
    b.qd_mvar = v[3];
    b.gs_mw = v[4];
    b.bs_mvar = v[5];
    b.vm_pu = v[7];
    b.va_deg = v[8];
    b.base_kv = v[9];
    b.vmax_pu = v[11];
    b.vmin_pu = v[12];
    if (!index_of_number.emplace(b.number, net.BusCount()).second) {
      throw InputError(Located(source, row.line, "duplicate bus number " + std::to_string(b.number)));
    }
    net.buses.push_back(b);
  }
  auto bus_index = [&](double number, const Row& row, const std::string& what) {
    const int n = AsInt(number, row, source, what);
    auto it = index_of_number.find(n);
    if (it == index_of_number.end()) {
      throw InputError(Located(source, row.line, what + " " + std::to_string(n) + " is not in mpc.bus"));
    }
    return it->second;
  };

  if (parsed.matrices.count("gen")) {
    const Matrix& gen = Require(parsed, "gen", kGenColumns, source);
    for (const Row& row : gen.rows) {
      RequireFinite(row, 0, 2, source, "gen");
      RequireFinite(row, 5, 5, source, "gen");
      RequireFinite(row, 7, 7, source, "gen");
      Generator g;
      g.bus = bus_index(row.values[0], row, "generator bus");
      g.pg_mw = row.values[1];
      g.qg_mvar = row.values[2];
      g.vg_pu = row.values[5];
      g.in_service = row.values[7] > 0.0;
      net.generators.push_back(g);
    }
  }
  const Matrix& branch = Require(parsed, "branch", kBranchColumns, source);
  for (const Row& row : branch.rows) {
    RequireFinite(row, 0, 4, source, "branch");
    RequireFinite(row, 8, 10, source, "branch");
    Branch br;
    br.from = bus_index(row.values[0], row, "branch from-bus");
    br.to = bus_index(row.values[1], row, "branch to-bus");
    br.r_pu = row.values[2];
    br.x_pu = row.values[3];
    br.b_pu = row.values[4];
    br.tap = row.values[8] == 0.0 ? 1.0 : row.values[8];
    br.shift_deg = row.values[9];
    br.in_service = row.values[10] > 0.0;
    if (br.r_pu < 0.0 || br.x_pu < 0.0) {
      throw InputError(Located(source, row.line, "branch has a negative resistance or reactance"));
    }
    net.branches.push_back(br);
  }
  if (parsed.matrices.count("gencost")) Require(parsed, "gencost", kGencostMinColumns, source);

  // Voltage set-points of regulated buses come from their generators.
  for (const Generator& g : net.generators) {
    if (g.in_service && (net.buses[g.bus].type == BusType::kSlack || net.buses[g.bus].type == BusType::kPV)) {
      net.buses[g.bus].vm_pu = g.vg_pu;
    }
  }
  ValidateNetwork(net, source);
  return net;
}

Network ReadMatpowerCase(const std::string& path) {
  return ParseMatpowerCase(core::ReadInputFile(path, core::kMaxCaseBytes, "MATPOWER case"), path);
}

std::string FormatMatpowerCase(const Network& net) {
  std::ostringstream out;
  out.precision(17);
  out << "function mpc = " << (net.name.empty() ? std::string("vvc_case") : net.name)
      << "\n% Written by vvc (grid::FormatMatpowerCase).\n";
  std::string ibers, svcs;
  for (const Device& d : net.devices) {
    std::string& list = d.kind == DeviceKind::kIber ? ibers : svcs;
    list += (list.empty() ? "" : ", ") + std::to_string(d.bus);
  }
  if (!net.devices.empty()) {
    out << "% Volt-Var devices (0-based bus indices): iber_buses: [" << ibers << "], svc_buses: [" << svcs
        << "]\n";
  }
  out << "mpc.version = '2';\nmpc.baseMVA = " << net.base_mva << ";\n\n";
  out << "%% bus_i type Pd Qd Gs Bs area Vm Va baseKV zone Vmax Vmin\nmpc.bus = [\n";
  for (const Bus& b : net.buses) {
    out << "\t" << b.number << "\t" << static_cast<int>(b.type) << "\t" << b.pd_mw << "\t" << b.qd_mvar
        << "\t" << b.gs_mw << "\t" << b.bs_mvar << "\t1\t" << b.vm_pu << "\t" << b.va_deg << "\t" << b.base_kv
        << "\t1\t" << b.vmax_pu << "\t" << b.vmin_pu << ";\n";
  }
  out << "];\n\n%% bus Pg Qg Qmax Qmin Vg mBase status Pmax Pmin\nmpc.gen = [\n";
  for (const Generator& g : net.generators) {
    out << "\t" << net.buses[g.bus].number << "\t" << g.pg_mw << "\t" << g.qg_mvar << "\t9999\t-9999\t"
        << g.vg_pu << "\t" << net.base_mva << "\t" << (g.in_service ? 1 : 0) << "\t9999\t-9999;\n";
  }
  out << "];\n\n%% fbus tbus r x b rateA rateB rateC ratio angle status angmin angmax\nmpc.branch = [\n";
  for (const Branch& br : net.branches) {
    out << "\t" << net.buses[br.from].number << "\t" << net.buses[br.to].number << "\t" << br.r_pu << "\t"
        << br.x_pu << "\t" << br.b_pu << "\t0\t0\t0\t" << (br.tap == 1.0 ? 0.0 : br.tap) << "\t"
        << br.shift_deg << "\t" << (br.in_service ? 1 : 0) << "\t-360\t360;\n";
  }
  out << "];\n";
  return out.str();
}

void WriteMatpowerCase(const Network& network, const std::string& path) {
  core::WriteFileAtomically(path, FormatMatpowerCase(network));
}

}  // namespace vvc::grid
