#include "sweep_index.h"

#include <cstdio>
#include <sstream>

namespace vvc::apps {
namespace {

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string FormatSeconds(double s) {
  if (s < 0) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", s);
  return buf;
}

}  // namespace

const char* ToString(TrialStatus status) {
  switch (status) {
    case TrialStatus::kPending:
      return "pending";
    case TrialStatus::kRunning:
      return "running";
    case TrialStatus::kDone:
      return "done";
    case TrialStatus::kFailed:
      return "failed";
    case TrialStatus::kInterrupted:
      return "interrupted";
  }
  return "?";
}

std::string FormatIndex(const SweepSpec& spec, const std::vector<Trial>& trials,
                        const std::vector<TrialState>& states) {
  std::ostringstream out;
  out << "trial,status,run_dir";
  for (const auto& column : spec.columns) out << "," << CsvField(column);
  out << ",exit_code,attempts,wall_seconds,rank,message\n";
  for (size_t i = 0; i < trials.size(); ++i) {
    const Trial& t = trials[i];
    const TrialState& s = states.at(i);
    out << CsvField(t.name) << "," << ToString(s.status) << "," << CsvField("trials/" + t.name);
    for (const auto& v : t.column_values) out << "," << CsvField(v);
    out << "," << (s.exit_code >= 0 ? std::to_string(s.exit_code) : "") << "," << s.attempts << ","
        << FormatSeconds(s.wall_seconds) << "," << s.rank << "," << CsvField(s.message) << "\n";
  }
  return out.str();
}

std::vector<std::vector<std::string>> ParseCsv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> row;
  std::string field;
  bool quoted = false, any = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
      continue;
    }
    any = true;
    if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      row.push_back(field);
      field.clear();
    } else if (c == '\n') {
      row.push_back(field);
      rows.push_back(row);
      row.clear();
      field.clear();
      any = false;
    } else if (c != '\r') {
      field += c;
    }
  }
  if (any) {
    row.push_back(field);
    rows.push_back(row);
  }
  return rows;
}

}  // namespace vvc::apps
