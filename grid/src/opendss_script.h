// A reader of OpenDSS script text into a flat list of commands, with
// Redirect and Compile resolved in place. It knows OpenDSS's syntax, not its
// objects: what a command or property means is the consumer's business (the
// three-phase network builder), which rejects what it does not support.
// Private to the grid library.
//
// The syntax follows OpenDSS's own reader (tshort/OpenDSS, Source/Parser/
// ParserDel.pas, Executive/ExecCommands.pas and ExecHelper.pas, 2017), the
// vintage of the IEEE test feeder scripts in tests/data/opendss:
//  - One physical line is one command. Its first word is the verb, matched
//    against OpenDSS's command list with OpenDSS's abbreviations (the first
//    command in its order that starts with the word: "calcv" is
//    "calcvoltagebases", "sol" is "solve"); a word that matches no command is
//    kept, lower-cased.
//  - Parameters are separated by blanks, tabs and commas; "name=value" (blanks
//    allowed around '=') is a property, anything else a positional value. A
//    value that starts with ( " ' [ or { runs to the first matching closer on
//    the same line: OpenDSS does not nest groups, so an opener of the same
//    kind inside one is an error here rather than a silently split value.
//  - Comments: '!' or "//" outside a group, to the end of the line; a line
//    that starts with "/*" in its first column opens a block comment, and the
//    line that contains "*/" closes it (the whole line is skipped). A block
//    does not extend past the end of its file.
//  - "~", "more" and "m" continue the previous command, which must be a New or
//    an Edit: OpenDSS applies them to its active object, and only those two
//    commands make the object of the previous command the active one.
//  - "Class.name.property=value ..." as the first word is an Edit of
//    Class.name; the properties after it are part of the same Edit.
//  - Redirect and Compile read the named file in place; their commands are
//    spliced into the list and the Redirect/Compile itself is not listed. The
//    name is relative to OpenDSS's current directory, which is the directory
//    of the file being read; as in OpenDSS, Compile leaves the current
//    directory at the compiled file's directory for the commands after it,
//    Redirect restores it. '\' is read as '/', each path component is matched
//    case-insensitively when the exact name does not exist (scripts written
//    on Windows), and ".dss" is appended to a name without an extension that
//    does not exist as given.
//
// Not supported, because the IEEE scripts do not need them: script variables
// (@name), and "cd", which is passed on as a command like any other (later
// Redirects do not follow it).
//
// Errors: every function throws core::InputError whose message names the file
// and line (and, for the value helpers, Command::Where() and the property).
// The reader is stateless between calls and safe to call from several threads.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace vvc::grid::dss {

struct Property {
  std::string name;   // lower case; "" for a positional value (no '=')
  std::string value;  // as written, outer quotes/brackets kept (the value helpers below strip them)
};

struct Command {
  std::string file;  // the file it came from (the path as opened)
  int line = 0;      // 1-based line where the command starts
  // Lower case: "new", "edit", "set", "clear", "solve", "calcvoltagebases", or any other first word
  // (OpenDSS's command name when the word abbreviates one).
  std::string verb;
  std::string object_class;  // for new/edit: lower case class ("line", "linecode", "circuit", ...)
  std::string object_name;   // for new/edit: lower case name (may contain dots: "New A.b.c" names "b.c")
  std::vector<Property> properties;  // in order, continuation lines appended
  // "<file>:<line> (<class>.<name>)", or "<file>:<line>" without an object: for error messages.
  std::string Where() const;
};

// Reads the script at `path` and, in place, every file it Redirects or Compiles.
// Throws core::InputError naming file and line for: a missing file (and what was looked for), a
// Redirect cycle, an unterminated /* comment or quote or bracket, a continuation line with no New or
// Edit before it, a New or Edit without Class.name, an empty value (OpenDSS stops reading the line
// there), a file that is not text (NUL bytes). core::IoError when an existing file cannot be read.
std::vector<Command> ReadScript(const std::string& path);

// The same from text (tests, fuzzing): `source_name` names it in commands and messages; Redirect and
// Compile are resolved relative to `directory` ("" means the current directory).
std::vector<Command> ReadScriptText(const std::string& text, const std::string& source_name,
                                    const std::string& directory);

// The same from files in memory (name -> text; the built-in feeders): `master` first, its Redirects
// and Compiles found among `files` by file name, case-insensitively, ".dss" optional.
std::vector<Command> ReadScriptFiles(const std::map<std::string, std::string>& files,
                                     const std::string& master);

// Value helpers. Each throws core::InputError naming cmd.Where() and the property when the value is
// malformed.

// A decimal number ("2.4", "-0.08", ".5", "1e3"), or OpenDSS's in-line RPN math when the value is
// grouped ("(8 1000 /)", "[0.00625 3 * 1 +]"; a grouped single number is that number). Operators, as
// OpenDSS's RPN.pas: + - * / ^ (y to the x), sqr, sqrt, inv, ln, log10, exp, pi, swap, rollup (dup),
// rolldn (drop), and sin cos tan asin acos atan atan2 in degrees. Stricter than OpenDSS, whose
// calculator keeps its stack between values: a missing operand, more than one value left, an unknown
// word or a result that is not finite is an error.
double Number(const Command& cmd, const Property& p);

// An array: "[1 2 3]", "(1 2 3)", "\"1 2 3\"", "'1 2 3'" or "{1 2 3}", elements separated by blanks
// and/or commas; a bare value is a 1-array. An element grouped with another kind of quote is RPN math
// ("[(1 2 +) 4]"), as in OpenDSS. '|' (a matrix row separator) is an error.
std::vector<double> Numbers(const Command& cmd, const Property& p);

// A matrix, rows separated by '|': a lower triangle (row i has i+1 entries,
// "(0.3465 | 0.1560 0.3375 | 0.1580 0.1535 0.3414)") expands to the full symmetric n x n; a full
// n x n matrix is returned as is (OpenDSS reads only the lower triangle of its symmetric-matrix
// properties such as rmatrix, so a consumer of those should check symmetry); anything else is an
// error. Row-major: result[i][j] is row i, column j.
std::vector<std::vector<double>> Matrix(const Command& cmd, const Property& p);

// An array of words: "[650.1 RG60.1]", "(a, b)", "\"x y\""; a bare value is a 1-array. Case is
// kept (the consumer lower-cases bus names); an element's own quotes are removed.
std::vector<std::string> Strings(const Command& cmd, const Property& p);

// By first letter, case-insensitive, as OpenDSS's InterpretYesNo: y/t is true, n/f is false
// ("yes", "True", "no", "F"...). Anything else is an error, "1" and "0" included: OpenDSS reads every
// value that does not start with y or t as false, so "1" would mean false there.
bool Bool(const Command& cmd, const Property& p);

// ASCII lower case (OpenDSS's names and keywords are case-insensitive).
std::string Lower(std::string text);

}  // namespace vvc::grid::dss
