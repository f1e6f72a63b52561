#include "opendss_script.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <system_error>
#include <utility>

#include "vvc/core/error.h"

namespace vvc::grid::dss {
namespace {

namespace fs = std::filesystem;
using core::InputError;
using core::Located;

// OpenDSS's executive commands in its order (ExecCommands.pas), lower-cased. The order decides what
// an abbreviation names: OpenDSS takes the first command that starts with the word.
// clang-format off
constexpr const char* kCommands[] = {
    "new", "edit", "more", "m", "~", "select", "save", "show", "solve", "enable", "disable", "plot",
    "reset", "compile", "set", "dump", "open", "close", "//", "redirect", "help", "quit", "?", "next",
    "panel", "sample", "clear", "about", "calcvoltagebases", "setkvbase", "buildy", "get", "init", "export",
    "fileedit", "voltages", "currents", "powers", "seqvoltages", "seqcurrents", "seqpowers", "losses",
    "phaselosses", "cktlosses", "allocateloads", "formedit", "totals", "capacity", "classes", "userclasses",
    "zsc", "zsc10", "zscrefresh", "ysc", "puvoltages", "varvalues", "varnames", "buscoords", "makebuslist",
    "makeposseq", "reduce", "interpolate", "alignfile", "top", "rotate", "vdiff", "summary", "distribute",
    "di_plot", "comparecases", "yearlycurves", "cd", "visualize", "closedi", "doscmd", "estimate",
    "reconductor", "_initsnap", "_solvenocontrol", "_samplecontrols", "_docontrolactions",
    "_showcontrolqueue", "_solvedirect", "_solvepflow", "addbusmarker", "guids", "setloadandgenkv",
    "cvrtloadshapes", "nodediff", "rephase", "setbusxy", "updatestorage", "obfuscate", "latlongcoords",
    "batchedit", "pstcalc", "variable", "reprocessbuses", "clearbusmarkers", "relcalc", "var", "cleanup",
    "finishtimestep", "nodelist"};
// clang-format on
static_assert(sizeof(kCommands) / sizeof(kCommands[0]) == 104, "OpenDSS 2017 has 104 executive commands");

bool IsBlank(char c) { return c == ' ' || c == '\t'; }

bool IsDigit(char c) { return c >= '0' && c <= '9'; }

// The closer of a group that `c` opens, or '\0' (ParserDel's BeginQuoteChars and EndQuoteChars).
char CloserOf(char c) {
  switch (c) {
    case '(':
      return ')';
    case '[':
      return ']';
    case '{':
      return '}';
    case '"':
      return '"';
    case '\'':
      return '\'';
    default:
      return '\0';
  }
}

bool CommentAt(const std::string& text, size_t i) {
  return text[i] == '!' || (text[i] == '/' && i + 1 < text.size() && text[i + 1] == '/');
}

bool IsGrouped(const std::string& value) {
  return value.size() >= 2 && CloserOf(value.front()) != '\0' && value.back() == CloserOf(value.front());
}

std::string Unquote(const std::string& value) {
  return IsGrouped(value) ? value.substr(1, value.size() - 2) : value;
}

// OpenDSS's command named by `word` (lower case): the exact name, else the first that starts with
// it; `word` itself when none does.
std::string CommandName(const std::string& word) {
  for (const char* command : kCommands) {
    if (word == command) return word;
  }
  for (const char* command : kCommands) {
    if (std::string(command).compare(0, word.size(), word) == 0) return command;
  }
  return word;
}

// Splits one command line into its parameters as OpenDSS's TParser does, but fails where TParser
// would silently misread it: a group not closed on the line, a group nested in one of its own kind,
// an empty value (the objects' editors stop reading a line at the first empty value), a stray '='.
std::vector<Property> SplitLine(const std::string& line, const std::string& source, int line_number) {
  const auto fail = [&](const std::string& what) { throw InputError(Located(source, line_number, what)); };
  const size_t n = line.size();
  size_t i = 0;
  const auto skip_blanks = [&] {
    while (i < n && IsBlank(line[i])) ++i;
  };
  const auto at_end = [&] { return i >= n || CommentAt(line, i); };
  const auto column = [&](size_t at) { return std::to_string(at + 1); };
  // Reads the token at i (a non-blank that starts no comment).
  const auto read_token = [&]() -> std::string {
    const char opener = line[i];
    const char closer = CloserOf(opener);
    if (closer != '\0') {
      const size_t close = line.find(closer, i + 1);
      if (close == std::string::npos) {
        fail(std::string("'") + opener + "' at column " + column(i) + " is not closed by '" + closer +
             "' on its line");
      }
      const size_t nested = closer == opener ? std::string::npos : line.find(opener, i + 1);
      if (nested < close) {
        fail(std::string("'") + opener + "' at column " + column(nested) +
             " inside the group opened at column " + column(i) +
             ": OpenDSS does not nest groups, it would end both at the first '" + closer + "'");
      }
      std::string token = line.substr(i, close + 1 - i);
      i = close + 1;
      return token;
    }
    const size_t start = i;
    while (i < n && !IsBlank(line[i]) && line[i] != ',' && line[i] != '=' && !CommentAt(line, i)) ++i;
    return line.substr(start, i - start);
  };

  std::vector<Property> params;
  skip_blanks();
  while (!at_end()) {
    const size_t start = i;
    std::string token = read_token();
    skip_blanks();
    Property param;
    if (i < n && line[i] == '=') {
      if (token.empty()) fail("'=' at column " + column(i) + " has no property name before it");
      param.name = Lower(token);
      ++i;
      skip_blanks();
      if (!at_end() && line[i] != ',' && line[i] != '=') param.value = read_token();
      skip_blanks();
      if (i < n && line[i] == '=') {
        fail("unexpected '=' at column " + column(i) + " after " + param.name + "=" + param.value);
      }
    } else {
      param.value = std::move(token);
    }
    if (Unquote(param.value).empty()) {
      fail((param.name.empty() ? "empty value at column " + column(start)
                               : "property '" + param.name + "' has an empty value") +
           " (OpenDSS stops reading the line there)");
    }
    params.push_back(std::move(param));
    if (i < n && line[i] == ',') {
      ++i;
      skip_blanks();
    }
  }
  return params;
}

// `path` when it exists, else the same path with each component that does not exist replaced by
// the one entry of its directory whose name differs only in case (scripts written on Windows);
// nullopt when a component matches none. Throws when one matches several.
std::optional<fs::path> FindPath(const fs::path& path, const std::string& source, int line) {
  std::error_code error;
  if (fs::exists(path, error)) return path;
  fs::path found = path.root_path();
  for (const fs::path& part : path.relative_path()) {
    if (part.empty()) continue;
    const fs::path next = found / part;
    if (part == "." || part == ".." || fs::exists(next, error)) {
      found = next;
      continue;
    }
    const std::string wanted = Lower(part.string());
    std::vector<std::string> matches;
    const fs::path directory = found.empty() ? fs::path(".") : found;
    for (fs::directory_iterator it(directory, error), end; !error && it != end; it.increment(error)) {
      const std::string name = it->path().filename().string();
      if (Lower(name) == wanted) matches.push_back(name);
    }
    if (matches.empty()) return std::nullopt;
    if (matches.size() > 1) {
      std::sort(matches.begin(), matches.end());
      std::string names;
      for (const std::string& name : matches) names += (names.empty() ? "'" : ", '") + name + "'";
      throw InputError(Located(source, line,
                               "'" + next.string() + "' is ambiguous: " + names + " in '" +
                                   directory.string() + "' differ only in case"));
    }
    found /= matches.front();
  }
  return found;
}

// Reads scripts into one list of commands, following Redirect and Compile.
class Reader {
 public:
  explicit Reader(std::string directory) : directory_(std::move(directory)) {}
  // Files in memory instead of the file system (built-in feeders): names
  // matched case-insensitively, directories ignored.
  explicit Reader(const std::map<std::string, std::string>* files) : files_(files) {}

  // Reads the file `name` in place, for a Compile or a Redirect named at source:line (source ""
  // for the script ReadScript was given).
  void Include(const std::string& name, bool is_compile, const std::string& source, int line);
  void ReadText(const std::string& text, const std::string& source);
  std::vector<Command> Take() { return std::move(commands_); }

 private:
  void ReadLine(const std::string& line, const std::string& source, int line_number);

  // Include from files_: the text of `name` (its file-name part, any case, ".dss" optional).
  void IncludeFromMemory(const std::string& name, const std::string& source, int line);

  std::vector<Command> commands_;
  // OpenDSS's current directory, against which file names resolve; "" is the process's.
  std::string directory_;
  const std::map<std::string, std::string>* files_ = nullptr;
  // The files being read, outermost first, as (canonical path, path as opened): a Redirect of one
  // of them is a cycle.
  std::vector<std::pair<std::string, std::string>> open_files_;
};

void Reader::IncludeFromMemory(const std::string& name, const std::string& source, int line) {
  const auto fail = [&](const std::string& what) {
    throw InputError(source.empty() ? Located(name, 0, what) : Located(source, line, what));
  };
  std::string portable = name;
  std::replace(portable.begin(), portable.end(), '\\', '/');
  const std::string base = Lower(fs::path(portable).filename().string());
  const std::string* text = nullptr;
  std::string as_opened;
  for (const auto& [file, content] : *files_) {
    const std::string lower = Lower(file);
    if (lower == base || (base.find('.') == std::string::npos && lower == base + ".dss")) {
      text = &content;
      as_opened = file;
    }
  }
  if (text == nullptr) fail("file '" + name + "' is not among the built-in feeder's files");
  for (const auto& open : open_files_) {
    if (open.first == as_opened) fail("Redirect cycle through " + as_opened);
  }
  open_files_.emplace_back(as_opened, as_opened);
  ReadText(*text, as_opened);
  open_files_.pop_back();
}

void Reader::Include(const std::string& name, bool is_compile, const std::string& source, int line) {
  if (files_ != nullptr) return IncludeFromMemory(name, source, line);
  const auto fail = [&](const std::string& what) {
    throw InputError(source.empty() ? Located(name, 0, what) : Located(source, line, what));
  };
  std::string portable = name;
  std::replace(portable.begin(), portable.end(), '\\', '/');
  const fs::path wanted = directory_.empty() ? fs::path(portable) : fs::path(directory_) / portable;
  std::string looked_for = "'" + wanted.string() + "'";
  std::optional<fs::path> found = FindPath(wanted, source, line);
  if (!found && wanted.filename().string().find('.') == std::string::npos) {
    // As OpenDSS's DoRedirect: a name without an extension may leave out ".dss".
    fs::path with_extension = wanted;
    with_extension += ".dss";
    looked_for += " and '" + with_extension.string() + "'";
    found = FindPath(with_extension, source, line);
  }
  const std::string kind = source.empty() ? "script" : is_compile ? "Compile file" : "Redirect file";
  if (!found) {
    fail(kind + " '" + name + "' not found: looked for " + looked_for +
         ", each name also compared case-insensitively");
  }
  std::error_code error;
  if (fs::is_directory(*found, error)) fail(kind + " '" + found->string() + "' is a directory");
  const std::string as_opened = found->string();
  fs::path canonical = fs::weakly_canonical(*found, error);
  if (error) canonical = fs::absolute(*found, error);
  for (size_t k = 0; k < open_files_.size(); ++k) {
    if (open_files_[k].first != canonical.string()) continue;
    std::string chain;
    for (size_t j = k; j < open_files_.size(); ++j) chain += open_files_[j].second + " -> ";
    fail("Redirect cycle: " + chain + as_opened);
  }
  std::ifstream in(*found, std::ios::binary);
  std::ostringstream text;
  if (in) text << in.rdbuf();
  if (!in || in.bad()) {
    const std::string what = "cannot read " + kind + " '" + as_opened + "'";
    throw core::IoError(source.empty() ? Located(name, 0, what) : Located(source, line, what));
  }
  const std::string saved_directory = directory_;
  directory_ = found->parent_path().string();
  open_files_.emplace_back(canonical.string(), as_opened);
  ReadText(text.str(), as_opened);
  open_files_.pop_back();
  // Compile, unlike Redirect, leaves OpenDSS in the directory of the file it read.
  if (!is_compile) directory_ = saved_directory;
}

void Reader::ReadText(const std::string& text, const std::string& source) {
  size_t pos = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;  // a UTF-8 byte order mark
  int line_number = 0;
  bool in_block_comment = false;  // OpenDSS ends a block comment at the end of its file
  int block_comment_line = 0;
  while (pos < text.size()) {
    size_t end = text.find_first_of("\r\n", pos);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(pos, end - pos);
    pos = end;
    if (pos < text.size()) pos += text.compare(pos, 2, "\r\n") == 0 ? 2 : 1;
    ++line_number;
    if (line.find('\0') != std::string::npos) {
      throw InputError(Located(source, line_number, "NUL byte: not a text file (UTF-16, or binary?)"));
    }
    // As OpenDSS's DoRedirect: "/*" opens a block only in the first column, and the line that
    // contains "*/" (possibly the same one) closes it; those lines are skipped whole.
    if (!in_block_comment && line.compare(0, 2, "/*") == 0) {
      in_block_comment = true;
      block_comment_line = line_number;
    }
    if (in_block_comment) {
      if (line.find("*/") != std::string::npos) in_block_comment = false;
      continue;
    }
    ReadLine(line, source, line_number);
  }
  if (in_block_comment) {
    throw InputError(Located(source, block_comment_line,
                             "the block comment opened here by '/*' is not closed by '*/' before the end of "
                             "the file"));
  }
}

void Reader::ReadLine(const std::string& line, const std::string& source, int line_number) {
  const auto fail = [&](const std::string& what) { throw InputError(Located(source, line_number, what)); };
  std::vector<Property> params = SplitLine(line, source, line_number);
  if (params.empty()) return;
  const Property& first = params.front();
  Command command;
  command.file = source;
  command.line = line_number;

  if (!first.name.empty()) {
    // "Class.name.property=value": as OpenDSS's ParseObjName, the first dot ends the class and the
    // second the object's name.
    const size_t dot1 = first.name.find('.');
    const size_t dot2 = dot1 == std::string::npos ? std::string::npos : first.name.find('.', dot1 + 1);
    if (dot2 == std::string::npos || dot1 == 0 || dot2 == dot1 + 1 || dot2 + 1 == first.name.size()) {
      fail("'" + first.name +
           "=' is not Class.name.property=value (OpenDSS would set a property of its active object, "
           "which this reader does not track)");
    }
    command.verb = "edit";
    command.object_class = first.name.substr(0, dot1);
    command.object_name = first.name.substr(dot1 + 1, dot2 - dot1 - 1);
    command.properties.push_back({first.name.substr(dot2 + 1), first.value});
    command.properties.insert(command.properties.end(), params.begin() + 1, params.end());
    commands_.push_back(std::move(command));
    return;
  }

  const std::string word = Lower(Unquote(first.value));
  if (word.compare(0, 2, "/*") == 0) fail("'/*' opens a block comment only in the first column of a line");
  if (word.compare(0, 2, "*/") == 0) fail("'*/' without a block comment opened by '/*'");
  command.verb = CommandName(word);

  if (command.verb == "more" || command.verb == "m" || command.verb == "~") {
    if (commands_.empty()) fail("continuation line ('" + first.value + "') with no command before it");
    Command& previous = commands_.back();
    if (previous.verb != "new" && previous.verb != "edit") {
      fail("continuation line ('" + first.value + "') after '" + previous.verb + "' at " + previous.Where() +
           ": OpenDSS would apply it to its active object, which only a New or an Edit before it makes "
           "certain");
    }
    previous.properties.insert(previous.properties.end(), params.begin() + 1, params.end());
    return;
  }
  if (command.verb == "redirect" || command.verb == "compile") {
    if (params.size() < 2) fail("'" + first.value + "' without a file name");
    Include(Unquote(params[1].value), command.verb == "compile", source, line_number);
    return;
  }
  size_t first_property = 1;
  if (command.verb == "new" || command.verb == "edit") {
    if (params.size() < 2) fail("'" + first.value + "' without Class.name");
    const Property& object = params[1];
    // As OpenDSS's GetObjClassAndName: a named first parameter must be "object" or an abbreviation.
    const size_t shortest = std::min(object.name.size(), std::string("object").size());
    if (!object.name.empty() && object.name.compare(0, shortest, std::string("object"), 0, shortest) != 0) {
      fail("'" + first.value + "' expects Class.name or object=Class.name first, not '" + object.name + "='");
    }
    const std::string full_name = Unquote(object.value);
    const size_t dot = full_name.find('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == full_name.size()) {
      fail("'" + first.value + " " + full_name +
           "': Class.name expected (OpenDSS would assume the class of the previous object)");
    }
    command.object_class = Lower(full_name.substr(0, dot));
    command.object_name = Lower(full_name.substr(dot + 1));
    first_property = 2;
  }
  command.properties.assign(params.begin() + first_property, params.end());
  commands_.push_back(std::move(command));
}

// ---------------------------------------------------------------------------------------------------
// Values

[[noreturn]] void Malformed(const Command& cmd, const Property& p, const std::string& why) {
  const std::string what = p.name.empty() ? "positional value" : "property '" + p.name + "'";
  throw InputError(cmd.Where() + ": " + what + " = '" + p.value + "': " + why);
}

// A decimal number as Pascal's Val reads one (no hexadecimal, inf or nan, which strtod would
// take); false when `text` is not one or is out of range.
bool ParseDecimal(const std::string& text, double* value) {
  const size_t n = text.size();
  size_t i = 0;
  if (i < n && (text[i] == '+' || text[i] == '-')) ++i;
  const auto skip_digits = [&] {
    const size_t start = i;
    while (i < n && IsDigit(text[i])) ++i;
    return i - start;
  };
  size_t mantissa_digits = skip_digits();
  if (i < n && text[i] == '.') {
    ++i;
    mantissa_digits += skip_digits();
  }
  if (mantissa_digits == 0) return false;
  if (i < n && (text[i] == 'e' || text[i] == 'E')) {
    ++i;
    if (i < n && (text[i] == '+' || text[i] == '-')) ++i;
    if (skip_digits() == 0) return false;
  }
  if (i != n) return false;
  const char* begin = text.data() + (text[0] == '+' ? 1 : 0);
  const auto [end, error] = std::from_chars(begin, text.data() + n, *value);
  return error == std::errc() && end == text.data() + n && std::isfinite(*value);
}

// OpenDSS's in-line RPN math (RPN.pas) on `text`, the inside of a grouped value.
double EvaluateRpn(const std::string& text, const Command& cmd, const Property& p) {
  // OpenDSS's own degree conversion, not M_PI / 180, so that trigonometry agrees with it exactly.
  constexpr double kDegreesToRadians = 3.14159265359 / 180.0;
  constexpr double kRadiansToDegrees = 1.0 / kDegreesToRadians;
  constexpr double kPi = 3.14159265358979323846;  // "pi" pushes Delphi's full-precision pi
  std::vector<double> stack;
  const auto need = [&](size_t count, const std::string& op) {
    if (stack.size() < count) {
      Malformed(cmd, p, "in-line math '" + op + "' needs " + std::to_string(count) + " operand(s)");
    }
  };
  std::string token;
  std::string word_text = text;
  std::replace(word_text.begin(), word_text.end(), ',', ' ');
  std::replace(word_text.begin(), word_text.end(), '\t', ' ');
  std::istringstream tokens(word_text);
  while (tokens >> token) {
    double number = 0.0;
    if (ParseDecimal(token, &number)) {
      stack.push_back(number);
      continue;
    }
    const std::string op = Lower(token);
    if (op == "+" || op == "-" || op == "*" || op == "/" || op == "^" || op == "atan2") {
      need(2, op);
      const double x = stack.back();
      stack.pop_back();
      double& y = stack.back();
      if (op == "+") y = y + x;
      if (op == "-") y = y - x;
      if (op == "*") y = y * x;
      if (op == "/") y = y / x;
      if (op == "^") y = std::pow(y, x);
      if (op == "atan2") y = kRadiansToDegrees * std::atan2(y, x);
    } else if (op == "sqrt" || op == "sqr" || op == "inv" || op == "ln" || op == "log10" || op == "exp" ||
               op == "sin" || op == "cos" || op == "tan" || op == "asin" || op == "acos" || op == "atan") {
      need(1, op);
      double& x = stack.back();
      if (op == "sqrt") x = std::sqrt(x);
      if (op == "sqr") x = x * x;
      if (op == "inv") x = 1.0 / x;
      if (op == "ln") x = std::log(x);
      if (op == "log10") x = std::log10(x);
      if (op == "exp") x = std::exp(x);
      if (op == "sin") x = std::sin(kDegreesToRadians * x);
      if (op == "cos") x = std::cos(kDegreesToRadians * x);
      if (op == "tan") x = std::tan(kDegreesToRadians * x);
      if (op == "asin") x = kRadiansToDegrees * std::asin(x);
      if (op == "acos") x = kRadiansToDegrees * std::acos(x);
      if (op == "atan") x = kRadiansToDegrees * std::atan(x);
    } else if (op == "pi") {
      stack.push_back(kPi);
    } else if (op == "swap") {
      need(2, op);
      std::swap(stack[stack.size() - 1], stack[stack.size() - 2]);
    } else if (op == "rollup") {  // OpenDSS's stack rolls up with X kept: X is duplicated
      need(1, op);
      stack.push_back(stack.back());
    } else if (op == "rolldn") {  // rolls down: X is dropped
      need(1, op);
      stack.pop_back();
    } else {
      Malformed(cmd, p, "'" + token + "' is neither a number nor an in-line math operator");
    }
  }
  if (stack.size() != 1) {
    Malformed(cmd, p, "in-line math leaves " + std::to_string(stack.size()) + " values, one expected");
  }
  if (!std::isfinite(stack.back())) Malformed(cmd, p, "in-line math gives a value that is not finite");
  return stack.back();
}

// Splits the inside of a group into elements separated by blanks and/or commas, and into rows at
// '|' when `rows` is set (a row-less '|' is part of an element). An element that starts with a
// quote runs to its closer, quotes kept.
std::vector<std::vector<std::string>> SplitElements(const std::string& text, bool rows, const Command& cmd,
                                                    const Property& p) {
  std::vector<std::vector<std::string>> result(1);
  const size_t n = text.size();
  size_t i = 0;
  const auto separates = [&](char c) { return IsBlank(c) || c == ',' || (rows && c == '|'); };
  while (i < n) {
    const char c = text[i];
    if (rows && c == '|') {
      result.emplace_back();
      ++i;
      continue;
    }
    if (separates(c)) {
      ++i;
      continue;
    }
    const char closer = CloserOf(c);
    if (closer != '\0') {
      const size_t close = text.find(closer, i + 1);
      if (close == std::string::npos) Malformed(cmd, p, std::string("'") + c + "' is not closed");
      result.back().push_back(text.substr(i, close + 1 - i));
      i = close + 1;
      continue;
    }
    const size_t start = i;
    while (i < n && !separates(text[i])) ++i;
    result.back().push_back(text.substr(start, i - start));
  }
  return result;
}

double ElementNumber(const std::string& element, const Command& cmd, const Property& p) {
  if (IsGrouped(element)) return EvaluateRpn(Unquote(element), cmd, p);
  double value = 0.0;
  if (!ParseDecimal(element, &value)) Malformed(cmd, p, "'" + element + "' is not a decimal number");
  return value;
}

}  // namespace

std::string Lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

std::string Command::Where() const {
  std::string where = file + ":" + std::to_string(line);
  if (!object_class.empty()) where += " (" + object_class + "." + object_name + ")";
  return where;
}

std::vector<Command> ReadScript(const std::string& path) {
  Reader reader(/*directory=*/"");
  reader.Include(path, /*is_compile=*/true, /*source=*/"", /*line=*/0);
  return reader.Take();
}

std::vector<Command> ReadScriptText(const std::string& text, const std::string& source_name,
                                    const std::string& directory) {
  Reader reader(directory);
  reader.ReadText(text, source_name);
  return reader.Take();
}

std::vector<Command> ReadScriptFiles(const std::map<std::string, std::string>& files,
                                     const std::string& master) {
  Reader reader(&files);
  reader.Include(master, /*is_compile=*/false, "", 0);
  return reader.Take();
}

double Number(const Command& cmd, const Property& p) {
  if (IsGrouped(p.value)) return EvaluateRpn(Unquote(p.value), cmd, p);
  double value = 0.0;
  if (!ParseDecimal(p.value, &value)) Malformed(cmd, p, "not a decimal number");
  return value;
}

std::vector<double> Numbers(const Command& cmd, const Property& p) {
  const std::vector<std::vector<std::string>> rows = SplitElements(Unquote(p.value), /*rows=*/true, cmd, p);
  if (rows.size() > 1) Malformed(cmd, p, "'|' separates matrix rows, but a vector is expected");
  std::vector<double> values;
  for (const std::string& element : rows.front()) values.push_back(ElementNumber(element, cmd, p));
  return values;
}

std::vector<std::vector<double>> Matrix(const Command& cmd, const Property& p) {
  const std::vector<std::vector<std::string>> rows = SplitElements(Unquote(p.value), /*rows=*/true, cmd, p);
  const size_t order = rows.size();
  bool lower_triangle = true;
  bool full = true;
  std::string sizes;
  for (size_t i = 0; i < order; ++i) {
    lower_triangle = lower_triangle && rows[i].size() == i + 1;
    full = full && rows[i].size() == order;
    sizes += (i == 0 ? "" : ", ") + std::to_string(rows[i].size());
  }
  if (!lower_triangle && !full) {
    Malformed(cmd, p,
              "rows of " + sizes + " entries are neither a lower triangle (1, 2, ..., " +
                  std::to_string(order) + ") nor a full " + std::to_string(order) + " x " +
                  std::to_string(order) + " matrix");
  }
  std::vector<std::vector<double>> matrix(order, std::vector<double>(order, 0.0));
  for (size_t i = 0; i < order; ++i) {
    for (size_t j = 0; j < rows[i].size(); ++j) {
      matrix[i][j] = ElementNumber(rows[i][j], cmd, p);
      if (lower_triangle) matrix[j][i] = matrix[i][j];
    }
  }
  return matrix;
}

std::vector<std::string> Strings(const Command& cmd, const Property& p) {
  const std::vector<std::vector<std::string>> rows = SplitElements(Unquote(p.value), /*rows=*/false, cmd, p);
  std::vector<std::string> words;
  for (const std::string& element : rows.front()) words.push_back(Unquote(element));
  return words;
}

bool Bool(const Command& cmd, const Property& p) {
  const std::string text = Unquote(p.value);
  if (!text.empty()) {
    switch (std::tolower(static_cast<unsigned char>(text[0]))) {
      case 'y':
      case 't':
        return true;
      case 'n':
      case 'f':
        return false;
      default:
        break;
    }
  }
  Malformed(cmd, p,
            "yes or no expected, read by first letter: y or t for yes, n or f for no (OpenDSS reads anything "
            "else as no)");
}

}  // namespace vvc::grid::dss
