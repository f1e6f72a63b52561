// Tests of the OpenDSS script reader against the IEEE test feeder scripts (tests/data/opendss), whose
// expected contents were counted independently with grep (the command is beside each number), and
// against small scripts written here for each syntax rule and each error.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "../../grid/src/opendss_script.h"
#include "apps_test_util.h"
#include "vvc/core/error.h"

namespace vvc::grid::dss {
namespace {

using apps::testing::TempDir;
using apps::testing::WriteText;
using core::InputError;

std::string Feeder(const std::string& relative) {
  return std::string(VVC_SOURCE_DIR) + "/tests/data/opendss/" + relative;
}

bool EndsWith(const std::string& text, const std::string& tail) {
  return text.size() >= tail.size() && text.compare(text.size() - tail.size(), tail.size(), tail) == 0;
}

// The commands that New or Edit `object_class`.`object_name`, in order.
std::vector<const Command*> Find(const std::vector<Command>& commands, const std::string& verb,
                                 const std::string& object_class, const std::string& object_name) {
  std::vector<const Command*> found;
  for (const Command& command : commands) {
    if (command.verb == verb && command.object_class == object_class && command.object_name == object_name) {
      found.push_back(&command);
    }
  }
  return found;
}

const Command& FindOne(const std::vector<Command>& commands, const std::string& verb,
                       const std::string& object_class, const std::string& object_name) {
  const std::vector<const Command*> found = Find(commands, verb, object_class, object_name);
  if (found.size() != 1) {
    ADD_FAILURE() << found.size() << " commands " << verb << " " << object_class << "." << object_name;
    static const Command kNone;
    return kNone;
  }
  return *found.front();
}

const Property& PropertyOf(const Command& command, const std::string& name) {
  for (const Property& property : command.properties) {
    if (property.name == name) return property;
  }
  ADD_FAILURE() << command.Where() << " has no property " << name;
  static const Property kNone;
  return kNone;
}

std::vector<Property> Properties(std::initializer_list<std::pair<const char*, const char*>> list) {
  std::vector<Property> properties;
  for (const auto& [name, value] : list) properties.push_back({name, value});
  return properties;
}

void ExpectProperties(const Command& command, const std::vector<Property>& expected) {
  ASSERT_EQ(command.properties.size(), expected.size()) << command.Where();
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(command.properties[i].name, expected[i].name) << command.Where() << " #" << i;
    EXPECT_EQ(command.properties[i].value, expected[i].value) << command.Where() << " #" << i;
  }
}

// The message of the InputError that reading `text` (as "bad.dss") throws; "" if none is thrown.
std::string TextError(const std::string& text, const std::string& directory = "") {
  try {
    ReadScriptText(text, "bad.dss", directory);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string FileError(const std::string& path) {
  try {
    ReadScript(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// A command with one property, for the value helpers.
Command OneProperty(const std::string& value) {
  Command command;
  command.file = "values.dss";
  command.line = 7;
  command.verb = "new";
  command.object_class = "line";
  command.object_name = "x";
  command.properties.push_back({"p", value});
  return command;
}

double NumberOf(const std::string& value) {
  const Command command = OneProperty(value);
  return Number(command, command.properties.front());
}

std::vector<double> NumbersOf(const std::string& value) {
  const Command command = OneProperty(value);
  return Numbers(command, command.properties.front());
}

std::vector<std::vector<double>> MatrixOf(const std::string& value) {
  const Command command = OneProperty(value);
  return Matrix(command, command.properties.front());
}

std::vector<std::string> StringsOf(const std::string& value) {
  const Command command = OneProperty(value);
  return Strings(command, command.properties.front());
}

bool BoolOf(const std::string& value) {
  const Command command = OneProperty(value);
  return Bool(command, command.properties.front());
}

// The message of the InputError that `helper` throws on `value`; "" if none.
template <typename Helper>
std::string ValueError(Helper helper, const std::string& value) {
  try {
    helper(value);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// ------------------------------------------------------------------------------------------------
// The IEEE feeders

TEST(OpenDssScript, ReadsEveryIeeeScript) {
  // The number of New commands each master defines with the files it redirects, outside block
  // comments, from grep (in tests/data/opendss):
  //   cnt(){ sed '/^\/\*/,/\*\//d' "$@" | grep -ic '^ *new '; }
  //   cnt ieee13/IEEE13Nodeckt.dss ieee13/IEEELineCodes.DSS                                     -> 74
  //   cnt ieee34/ieee34Mod1.dss ieee34/IEEELineCodes.DSS                                        -> 146
  //   cnt ieee34/ieee34Mod2.dss ieee34/IEEELineCodes.DSS                                        -> 135
  //   cnt ieee37/ieee37.dss ieee37/IEEELineCodes.DSS                                            -> 102
  //   cnt ieee123/IEEE123Master.dss ieee123/IEEE{LineCodes,123Regulators,123Loads}.DSS          -> 266
  const std::map<std::string, int> expected_new = {{"ieee13/IEEE13Nodeckt.dss", 74},
                                                   {"ieee34/ieee34Mod1.dss", 146},
                                                   {"ieee34/ieee34Mod2.dss", 135},
                                                   {"ieee37/ieee37.dss", 102},
                                                   {"ieee123/IEEE123Master.dss", 266}};
  for (const auto& [script, count] : expected_new) {
    SCOPED_TRACE(script);
    const std::vector<Command> commands = ReadScript(Feeder(script));
    int news = 0;
    for (const Command& command : commands) news += command.verb == "new";
    EXPECT_EQ(news, count);
    ASSERT_FALSE(commands.empty());
    EXPECT_EQ(commands.front().verb, "clear");
    EXPECT_EQ(commands.front().file, Feeder(script));
  }
  // Every command of the 13-node master and its line codes: the lines that are neither blank, nor a
  // comment, nor a continuation, nor a Redirect, outside block comments:
  //   sed '/^\/\*/,/\*\//d' ieee13/IEEE13Nodeckt.dss ieee13/IEEELineCodes.DSS | tr -d '\r' |
  //     grep -v '^[[:space:]]*$' | grep -v '^[[:space:]]*!' | grep -v '^[[:space:]]*//' |
  //     grep -v '^[[:space:]]*~' | grep -vic '^[[:space:]]*\(redirect\|compile\)'     -> 79
  EXPECT_EQ(ReadScript(Feeder("ieee13/IEEE13Nodeckt.dss")).size(), 79u);
  // The same for 123 (with its three redirected files) -> 269, and 34 Mod1 -> 217.
  EXPECT_EQ(ReadScript(Feeder("ieee123/IEEE123Master.dss")).size(), 269u);
  EXPECT_EQ(ReadScript(Feeder("ieee34/ieee34Mod1.dss")).size(), 217u);

  // The run scripts and the third-party variants, which Compile their masters (twice, for the run
  // scripts of 34) and edit them.
  for (const char* script : {"ieee34/Run_IEEE34Mod1.dss", "ieee34/Run_IEEE34Mod2.dss",
                             "ieee37/opendss_variant_bazrafshan/ieee37opendss.dss",
                             "ieee123/opendss_export_bazrafshan/Run_IEEE123Bus.DSS"}) {
    SCOPED_TRACE(script);
    EXPECT_FALSE(ReadScript(Feeder(script)).empty());
  }
}

TEST(OpenDssScript, Ieee13NewCommandsPerClass) {
  // From grep, the block comments removed and the line codes file included:
  //   sed '/^\/\*/,/\*\//d' IEEE13Nodeckt.dss IEEELineCodes.DSS |
  //     grep -io '^ *new  *\(object=\)\?[a-z]*\.' | tr 'A-Z' 'a-z' | sed 's/ *new *//; s/object=//' |
  //     sort | uniq -c
  // gives 2 capacitor, 1 circuit, 12 line, 36 linecode, 15 load, 3 regcontrol, 5 transformer; the
  // block comment's cndata and linegeometry are absent.
  const std::map<std::string, int> expected = {{"capacitor", 2},  {"circuit", 1}, {"line", 12},
                                               {"linecode", 36},  {"load", 15},   {"regcontrol", 3},
                                               {"transformer", 5}};
  std::map<std::string, int> counted;
  for (const Command& command : ReadScript(Feeder("ieee13/IEEE13Nodeckt.dss"))) {
    if (command.verb == "new") ++counted[command.object_class];
  }
  EXPECT_EQ(counted, expected);
}

TEST(OpenDssScript, Ieee13Contents) {
  const std::vector<Command> commands = ReadScript(Feeder("ieee13/IEEE13Nodeckt.dss"));
  const std::string master = Feeder("ieee13/IEEE13Nodeckt.dss");

  // grep -n 'New Line.650632' IEEE13Nodeckt.dss -> 132
  const Command& line = FindOne(commands, "new", "line", "650632");
  EXPECT_EQ(line.file, master);
  EXPECT_EQ(line.line, 132);
  EXPECT_EQ(line.Where(), master + ":132 (line.650632)");
  ExpectProperties(line, Properties({{"phases", "3"},
                                     {"bus1", "RG60.1.2.3"},
                                     {"bus2", "632.1.2.3"},
                                     {"linecode", "mtx601"},
                                     {"length", "2000"},
                                     {"units", "ft"}}));

  // "new circuit.IEEE13Nodeckt" continued by three "~" lines, one with a trailing comment.
  const Command& circuit = FindOne(commands, "new", "circuit", "ieee13nodeckt");
  ExpectProperties(circuit, Properties({{"basekv", "115"},
                                        {"pu", "1.0001"},
                                        {"phases", "3"},
                                        {"bus1", "SourceBus"},
                                        {"angle", "30"},
                                        {"mvasc3", "20000"},
                                        {"mvasc1", "21000"}}));

  // The substation transformer: RPN values and two continuation lines appended in order.
  const Command& sub = FindOne(commands, "new", "transformer", "sub");
  EXPECT_EQ(sub.line, 19);  // grep -n 'New Transformer.Sub' -> 19
  ExpectProperties(sub, Properties({{"phases", "3"},
                                    {"windings", "2"},
                                    {"xhl", "(8 1000 /)"},
                                    {"wdg", "1"},
                                    {"bus", "SourceBus"},
                                    {"conn", "delta"},
                                    {"kv", "115"},
                                    {"kva", "5000"},
                                    {"%r", "(.5 1000 /)"},
                                    {"wdg", "2"},
                                    {"bus", "650"},
                                    {"conn", "wye"},
                                    {"kv", "4.16"},
                                    {"kva", "5000"},
                                    {"%r", "(.5 1000 /)"}}));
  EXPECT_DOUBLE_EQ(Number(sub, PropertyOf(sub, "xhl")), 0.008);
  EXPECT_DOUBLE_EQ(Number(sub, sub.properties[8]), 0.0005);

  const Command& reg1 = FindOne(commands, "new", "transformer", "reg1");
  EXPECT_EQ(Numbers(reg1, PropertyOf(reg1, "kvas")), (std::vector<double>{1666, 1666}));
  EXPECT_EQ(Numbers(reg1, PropertyOf(reg1, "kvs")), (std::vector<double>{2.4, 2.4}));
  EXPECT_EQ(Strings(reg1, PropertyOf(reg1, "buses")), (std::vector<std::string>{"650.1", "RG60.1"}));
  EXPECT_DOUBLE_EQ(Number(reg1, PropertyOf(reg1, "%loadloss")), 0.01);

  // rmatrix = (0.3465 | 0.1560 0.3375 | 0.1580 0.1535 0.3414 ), expanded symmetric.
  const Command& mtx601 = FindOne(commands, "new", "linecode", "mtx601");
  const std::vector<std::vector<double>> r = Matrix(mtx601, PropertyOf(mtx601, "rmatrix"));
  const std::vector<std::vector<double>> expected_r = {
      {0.3465, 0.1560, 0.1580}, {0.1560, 0.3375, 0.1535}, {0.1580, 0.1535, 0.3414}};
  EXPECT_EQ(r, expected_r);
  EXPECT_EQ(PropertyOf(mtx601, "units").value, "mi");

  // mtx606 is defined once, after the block comment (grep -n 'Linecode.mtx606' -> 97), by the
  // corrected matrix, not by the block comment's original one (0.7982 ...).
  const Command& mtx606 = FindOne(commands, "new", "linecode", "mtx606");
  EXPECT_EQ(mtx606.line, 97);
  EXPECT_DOUBLE_EQ(Matrix(mtx606, PropertyOf(mtx606, "rmatrix"))[0][0], 0.791721);
  EXPECT_DOUBLE_EQ(Matrix(mtx606, PropertyOf(mtx606, "cmatrix"))[2][2], 383.948);
  for (const Command& command : commands) {
    EXPECT_FALSE(command.line > 70 && command.line < 96 && command.file == master) << command.Where();
    EXPECT_FALSE(command.line > 168 && command.file == master) << command.Where();  // the second block
    EXPECT_NE(command.object_class, "cndata");
    EXPECT_NE(command.object_class, "linegeometry");
  }

  // "redirect IEEELineCodes.dss" (line 46) finds IEEELineCodes.DSS and splices its 29 line codes
  // between XFM1 and mtx601 (grep -n 'New linecode.1 ' IEEELineCodes.DSS -> 7).
  size_t xfm1 = 0, code1 = 0, mtx601_index = 0;
  for (size_t i = 0; i < commands.size(); ++i) {
    if (commands[i].object_name == "xfm1") xfm1 = i;
    if (commands[i].object_class == "linecode" && commands[i].object_name == "1") code1 = i;
    if (commands[i].object_name == "mtx601") mtx601_index = i;
  }
  EXPECT_EQ(code1, xfm1 + 1);
  EXPECT_EQ(mtx601_index, code1 + 29);
  EXPECT_TRUE(EndsWith(commands[code1].file, "/ieee13/IEEELineCodes.DSS")) << commands[code1].file;
  EXPECT_EQ(commands[code1].line, 7);

  // The closing commands: lines 148-151.
  ASSERT_GE(commands.size(), 4u);
  const Command& set = commands[commands.size() - 4];
  EXPECT_EQ(set.verb, "set");
  EXPECT_EQ(set.line, 148);
  ExpectProperties(set, Properties({{"voltagebases", "[115, 4.16, .48]"}}));
  EXPECT_EQ(Numbers(set, set.properties[0]), (std::vector<double>{115, 4.16, 0.48}));
  EXPECT_EQ(commands[commands.size() - 3].verb, "calcvoltagebases");  // written "calcv"
  EXPECT_EQ(commands[commands.size() - 2].verb, "solve");
  const Command& buscoords = commands.back();
  EXPECT_EQ(buscoords.verb, "buscoords");
  ExpectProperties(buscoords, Properties({{"", "IEEE13Node_BusXY.csv"}}));
}

TEST(OpenDssScript, Ieee34Edits) {
  const std::vector<Command> commands = ReadScript(Feeder("ieee34/Run_IEEE34Mod1.dss"));
  // "Load.s860.vminpu=.85" lines, grep -c '^Load\.' ieee34Mod1.dss -> 68, read twice (two Compiles).
  int vminpu_edits = 0;
  for (const Command& command : commands) {
    if (command.verb == "edit" && command.object_class == "load") {
      ++vminpu_edits;
      ASSERT_EQ(command.properties.size(), 1u) << command.Where();
      EXPECT_EQ(command.properties[0].name, "vminpu");
      EXPECT_DOUBLE_EQ(Number(command, command.properties[0]), 0.85);
    }
  }
  EXPECT_EQ(vminpu_edits, 2 * 68);

  // "Transformer.reg1a.wdg=2 Tap=(0.00625  12  * 1 +)   ! Tap 12" is one Edit of two properties.
  const Command& tap = FindOne(commands, "edit", "transformer", "reg1a");
  ExpectProperties(tap, Properties({{"wdg", "2"}, {"tap", "(0.00625  12  * 1 +)"}}));
  EXPECT_DOUBLE_EQ(Number(tap, tap.properties[1]), 1.0 + 0.00625 * 12);
  EXPECT_EQ(tap.file, Feeder("ieee34/Run_IEEE34Mod1.dss"));

  // "New Energymeter.M1  Line.L1  1": positional values.
  const Command& meter = FindOne(commands, "new", "energymeter", "m1");
  ExpectProperties(meter, Properties({{"", "Line.L1"}, {"", "1"}}));

  // The quoted voltage bases of Mod1: Set VoltageBases = "69,24.9,4.16, .48".
  const Command& bases = *Find(commands, "set", "", "").front();
  EXPECT_EQ(Numbers(bases, PropertyOf(bases, "voltagebases")), (std::vector<double>{69, 24.9, 4.16, 0.48}));

  // new transformer.reg1a ... buses=(814.1 814r.1) conns='wye wye' kvs="14.376 14.376"
  const Command& reg1a = *Find(commands, "new", "transformer", "reg1a").front();
  EXPECT_EQ(Strings(reg1a, PropertyOf(reg1a, "buses")), (std::vector<std::string>{"814.1", "814r.1"}));
  EXPECT_EQ(Strings(reg1a, PropertyOf(reg1a, "conns")), (std::vector<std::string>{"wye", "wye"}));
  EXPECT_EQ(Numbers(reg1a, PropertyOf(reg1a, "kvs")), (std::vector<double>{14.376, 14.376}));
}

TEST(OpenDssScript, Ieee123CompileInParenthesesAndRedirectsInOtherCase) {
  // Run_IEEE123Bus.DSS: "Compile (IEEE123Master.dss)", which redirects "IEEELinecodes.DSS" (the file
  // is IEEELineCodes.DSS), then edits regulators; line 60, "Redirect CircuitplottingScripts.DSS",
  // names a file that was not copied, so reading stops there.
  const std::string run = Feeder("ieee123/Run_IEEE123Bus.DSS");
  const std::string message = FileError(run);
  EXPECT_NE(message.find(run + ":60:"), std::string::npos) << message;
  EXPECT_NE(message.find("CircuitplottingScripts.DSS"), std::string::npos) << message;

  const std::vector<Command> commands =
      ReadScript(Feeder("ieee123/opendss_export_bazrafshan/Run_IEEE123Bus.DSS"));
  const Command& creg3c = FindOne(commands, "new", "regcontrol", "creg3c");
  ExpectProperties(creg3c, Properties({{"like", "creg3a"}, {"transformer", "reg3c"}}));
  EXPECT_TRUE(EndsWith(creg3c.file, "/IEEE123Regulators.DSS")) << creg3c.file;
  const Command& tap = FindOne(commands, "edit", "transformer", "reg2a");
  EXPECT_DOUBLE_EQ(Number(tap, PropertyOf(tap, "tap")), 1.0 - 0.00625);
  const Command& maxtap = FindOne(commands, "edit", "regcontrol", "creg4c");
  ExpectProperties(maxtap, Properties({{"maxtapchange", "0"}}));
}

// ------------------------------------------------------------------------------------------------
// Syntax

TEST(OpenDssScript, PropertiesSpacesQuotesAndComments) {
  const std::vector<Command> commands = ReadScriptText(
      "New Line.A  rmatrix = (1 | 2 3)  bus1 = x.1 ,bus2=y , 5   ! a comment\n"
      "New Load.B bus1=\"a!b // c\" kw=[1 2]// another comment\n"
      "New Load.C name='it''s'\n"
      "  new   OBJ=Capacitor.Big.One {x y}\tkvar=1e3!c\n",
      "t.dss", "");
  ASSERT_EQ(commands.size(), 4u);
  ExpectProperties(commands[0],
                   Properties({{"rmatrix", "(1 | 2 3)"}, {"bus1", "x.1"}, {"bus2", "y"}, {"", "5"}}));
  ExpectProperties(commands[1], Properties({{"bus1", "\"a!b // c\""}, {"kw", "[1 2]"}}));
  // A group ends at its first closer; what follows is another token, as in OpenDSS.
  ExpectProperties(commands[2], Properties({{"name", "'it'"}, {"", "'s'"}}));
  EXPECT_EQ(commands[3].object_class, "capacitor");
  EXPECT_EQ(commands[3].object_name, "big.one");
  EXPECT_EQ(commands[3].line, 4);
  ExpectProperties(commands[3], Properties({{"", "{x y}"}, {"kvar", "1e3"}}));
}

TEST(OpenDssScript, VerbsAndAbbreviations) {
  const std::vector<Command> commands = ReadScriptText(
      "Clear\nsol mode=snap\nCALCV\nset a=b c=d\nshow voltages LN Nodes\nfoo bar\nInterpolate ! x\n"
      "Line.L1.R1=.04 x1=0.1\n\"edit\" Line.L1 r0=2\n",
      "t.dss", "");
  std::vector<std::string> verbs;
  for (const Command& command : commands) verbs.push_back(command.verb);
  EXPECT_EQ(verbs, (std::vector<std::string>{"clear", "solve", "calcvoltagebases", "set", "show", "foo",
                                             "interpolate", "edit", "edit"}));
  ExpectProperties(commands[3], Properties({{"a", "b"}, {"c", "d"}}));
  ExpectProperties(commands[4], Properties({{"", "voltages"}, {"", "LN"}, {"", "Nodes"}}));
  EXPECT_EQ(commands[3].Where(), "t.dss:4");
  EXPECT_EQ(commands[7].object_class, "line");
  EXPECT_EQ(commands[7].object_name, "l1");
  ExpectProperties(commands[7], Properties({{"r1", ".04"}, {"x1", "0.1"}}));
  ExpectProperties(commands[8], Properties({{"r0", "2"}}));
}

TEST(OpenDssScript, ContinuationLines) {
  const std::vector<Command> commands = ReadScriptText(
      "New Line.A bus1=a\n"
      "! a comment between\n"
      "\n"
      "~ bus2=b\n"
      "More length=2\n"
      "m units=ft\n"
      "  ~   phases=1 ! end\n"
      "Edit Line.A r1=1\n"
      "~ x1=2\n",
      "t.dss", "");
  ASSERT_EQ(commands.size(), 2u);
  ExpectProperties(
      commands[0],
      Properties({{"bus1", "a"}, {"bus2", "b"}, {"length", "2"}, {"units", "ft"}, {"phases", "1"}}));
  EXPECT_EQ(commands[0].line, 1);
  ExpectProperties(commands[1], Properties({{"r1", "1"}, {"x1", "2"}}));
}

TEST(OpenDssScript, BlockCommentsAndLineEnds) {
  const std::vector<Command> commands = ReadScriptText(
      "New Line.A\r\n"
      "/* one line */ New Line.Hidden\r\n"
      "New Line.B\r\n"
      "/*** several\r\n"
      "New Line.Hidden2 ! with * and ! inside\r\n"
      "****end*/ New Line.Hidden3\r"
      "New Line.C\n"
      "\xEF\xBB\xBF",  // a stray BOM-like sequence is an ordinary (unknown) word, not a line end
      "t.dss", "");
  ASSERT_EQ(commands.size(), 4u);
  EXPECT_EQ(commands[0].object_name, "a");
  EXPECT_EQ(commands[1].object_name, "b");
  EXPECT_EQ(commands[1].line, 3);
  EXPECT_EQ(commands[2].object_name, "c");
  EXPECT_EQ(commands[2].line, 7);  // a lone '\r' ends a line too
  EXPECT_EQ(commands[3].line, 8);

  // A UTF-8 byte order mark at the start of a file is skipped.
  const std::vector<Command> with_bom = ReadScriptText("\xEF\xBB\xBFNew Line.A\n", "t.dss", "");
  ASSERT_EQ(with_bom.size(), 1u);
  EXPECT_EQ(with_bom[0].verb, "new");
}

TEST(OpenDssScript, RedirectAndCompileResolveFilesAsOpenDss) {
  TempDir dir;
  WriteText(dir / "sub/Inner.DSS", "New Line.Inner\nRedirect other.dss\n");
  WriteText(dir / "sub/other.dss", "New Line.SubOther\n");
  WriteText(dir / "other.dss", "New Line.TopOther\n");
  WriteText(dir / "lines.dss", "New Line.NoExtension\n");
  WriteText(dir / "main.dss",
            "Redirect SUB\\inner.dss\n"  // backslash and another case, component by component
            "Redirect other.dss\n"       // Redirect restored the directory: the top one
            "Compile \"sub/inner.dss\"\n"
            "Redirect other.dss\n"   // Compile left it at sub/
            "Redirect ../lines\n");  // ".dss" appended to a name without extension
  const std::vector<Command> commands = ReadScript(dir / "main.dss");
  std::vector<std::string> names;
  for (const Command& command : commands) names.push_back(command.object_name);
  EXPECT_EQ(names, (std::vector<std::string>{"inner", "subother", "topother", "inner", "subother", "subother",
                                             "noextension"}));
  EXPECT_EQ(commands[0].file, (dir.path() / "sub/Inner.DSS").string());
  EXPECT_EQ(commands[0].line, 1);
  EXPECT_EQ(commands[1].file, (dir.path() / "sub/other.dss").string());

  // From text, relative to the directory given.
  const std::vector<Command> from_text = ReadScriptText("redirect OTHER.DSS\n", "t.dss", dir.path().string());
  ASSERT_EQ(from_text.size(), 1u);
  EXPECT_EQ(from_text[0].object_name, "topother");
}

// ------------------------------------------------------------------------------------------------
// Errors: each names the file and the line

TEST(OpenDssScript, ErrorsInTextNameFileAndLine) {
  struct Case {
    std::string text;
    const char* location;  // "bad.dss:<line>:"
    const char* detail;
  };
  const std::vector<Case> cases = {
      {"New Line.A\n/* open\nNew Line.B\n", "bad.dss:2:", "not closed by '*/'"},
      {"New Line.A\n\nNew Line.B bus1=\"a b\n", "bad.dss:3:", "'\"' at column 17 is not closed"},
      {"New Line.A rmatrix=(1 | 2 3\n", "bad.dss:1:", "'(' at column 20 is not closed"},
      {"New Line.A x=[1 [2] 3]\n", "bad.dss:1:", "does not nest"},
      {"! start\n~ bus1=a\n", "bad.dss:2:", "no command before it"},
      {"New Line.A\nSolve\nmore bus1=a\n", "bad.dss:3:", "after 'solve' at bad.dss:2"},
      {"Clear\nNew\n", "bad.dss:2:", "without Class.name"},
      {"Clear\n\nNew LineA bus1=x\n", "bad.dss:3:", "Class.name expected"},
      {"New name=Line.A\n", "bad.dss:1:", "not 'name='"},
      {"Edit .A\n", "bad.dss:1:", "Class.name expected"},
      {"New Line.A kw=\n", "bad.dss:1:", "property 'kw' has an empty value"},
      {"New Line.A kw=, kvar=2\n", "bad.dss:1:", "empty value"},
      {"New Line.A ,, x\n", "bad.dss:1:", "empty value at column 13"},  // the first ',' ends Line.A
      {"New Line.A, =2\n", "bad.dss:1:", "'=' at column 13 has no property name"},
      {"New Line.A =2\n", "bad.dss:1:", "not 'line.a='"},  // "Line.A =2" is the property line.a=2
      {"New Line.A a=b=c\n", "bad.dss:1:", "unexpected '='"},
      {"r1=5\n", "bad.dss:1:", "not Class.name.property=value"},
      {"L1.r1=5\n", "bad.dss:1:", "not Class.name.property=value"},
      {"New Line.A\n  /* indented\n*/\n", "bad.dss:2:", "first column"},
      {"New Line.A\n*/\n", "bad.dss:2:", "without a block comment"},
      {"Redirect\n", "bad.dss:1:", "without a file name"},
      {"Clear\nRedirect no_such_file.dss\n", "bad.dss:2:", "'no_such_file.dss' not found"},
      {std::string("New Line.A\nx\0y\n", 15), "bad.dss:2:", "not a text file"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string message = TextError(c.text);
    EXPECT_EQ(message.rfind(c.location, 0), 0u) << message;
    EXPECT_NE(message.find(c.detail), std::string::npos) << message;
  }
  // The same scripts without the mistake read (the oracle above cannot pass by accident).
  EXPECT_EQ(TextError("New Line.A\n/* open\nNew Line.B */\n"), "");
  EXPECT_EQ(TextError("New Line.A\n\nNew Line.B bus1=\"a b\"\n"), "");
  EXPECT_EQ(TextError("New Line.A\n~ bus1=a\n"), "");
}

TEST(OpenDssScript, ErrorsInFilesNameFileAndLine) {
  TempDir dir;
  // A missing file names what was looked for.
  WriteText(dir / "missing.dss", "Clear\nRedirect sub/absent\n");
  std::string message = FileError(dir / "missing.dss");
  EXPECT_EQ(message.rfind(dir / "missing.dss" + ":2:", 0), 0u) << message;
  EXPECT_NE(message.find(dir / "sub/absent"), std::string::npos) << message;
  EXPECT_NE(message.find(dir / "sub/absent.dss"), std::string::npos) << message;
  message = FileError(dir / "nothing_here.dss");
  EXPECT_EQ(message.rfind(dir / "nothing_here.dss" + ": script", 0), 0u) << message;

  // A cycle through two files, and a file that includes itself.
  WriteText(dir / "a.dss", "New Line.A\nRedirect b.dss\n");
  WriteText(dir / "b.dss", "New Line.B\n\nCompile A.DSS\n");
  message = FileError(dir / "a.dss");
  EXPECT_EQ(message.rfind(dir / "b.dss" + ":3:", 0), 0u) << message;
  // "A.DSS" resolves, case-insensitively, to a.dss: the file being read.
  EXPECT_NE(message.find("cycle: " + dir / "a.dss" + " -> " + dir / "b.dss" + " -> " + dir / "a.dss"),
            std::string::npos)
      << message;
  WriteText(dir / "self.dss", "Redirect ./self.dss\n");
  message = FileError(dir / "self.dss");
  EXPECT_EQ(message.rfind(dir / "self.dss" + ":1:", 0), 0u) << message;
  EXPECT_NE(message.find("cycle"), std::string::npos) << message;
  // Reading the same file twice in a row is no cycle.
  WriteText(dir / "twice.dss", "Redirect b2.dss\nCompile b2.dss\n");
  WriteText(dir / "b2.dss", "New Line.B2\n");
  EXPECT_EQ(ReadScript(dir / "twice.dss").size(), 2u);

  // Errors inside an included file name that file; a block comment ends with its file.
  WriteText(dir / "outer.dss", "New Line.A\nRedirect inner.dss\nNew Line.B */\n");
  WriteText(dir / "inner.dss", "New Line.I\n\n/* not closed here\n");
  message = FileError(dir / "outer.dss");
  EXPECT_EQ(message.rfind(dir / "inner.dss" + ":3:", 0), 0u) << message;

  // A binary (UTF-16) file.
  WriteText(dir / "utf16.dss", std::string("\xFF\xFEN\0e\0w\0", 8));
  message = FileError(dir / "utf16.dss");
  EXPECT_EQ(message.rfind(dir / "utf16.dss" + ":1:", 0), 0u) << message;
  EXPECT_NE(message.find("not a text file"), std::string::npos) << message;

  // Names that differ only in case are ambiguous when the exact one does not exist (Linux).
  WriteText(dir / "case/x.DSS", "New Line.X1\n");
  WriteText(dir / "case/x.dss", "New Line.X2\n");
  WriteText(dir / "case/main.dss", "Redirect x.dss\nRedirect X.Dss\n");
  message = FileError(dir / "case/main.dss");
  EXPECT_EQ(message.rfind(dir / "case/main.dss" + ":2:", 0), 0u) << message;
  EXPECT_NE(message.find("ambiguous"), std::string::npos) << message;
}

// ------------------------------------------------------------------------------------------------
// Values

TEST(OpenDssScript, NumbersAndInlineMath) {
  EXPECT_DOUBLE_EQ(NumberOf("2.4"), 2.4);
  EXPECT_DOUBLE_EQ(NumberOf("-0.08"), -0.08);
  EXPECT_DOUBLE_EQ(NumberOf(".5"), 0.5);
  EXPECT_DOUBLE_EQ(NumberOf("+5."), 5.0);
  EXPECT_DOUBLE_EQ(NumberOf("1e3"), 1000.0);
  EXPECT_DOUBLE_EQ(NumberOf("2.5E-2"), 0.025);
  EXPECT_DOUBLE_EQ(NumberOf("(8 1000 /)"), 0.008);
  EXPECT_DOUBLE_EQ(NumberOf("(.5 1000 /)"), 0.0005);
  EXPECT_DOUBLE_EQ(NumberOf("(0.00625 3 * 1 +)"), 1.01875);
  EXPECT_DOUBLE_EQ(NumberOf("(0.00625 -1 * 1 +)"), 0.99375);
  EXPECT_DOUBLE_EQ(NumberOf("[5]"), 5.0);
  EXPECT_DOUBLE_EQ(NumberOf("\"10 4 -\""), 6.0);
  EXPECT_DOUBLE_EQ(NumberOf("(2 10 ^)"), 1024.0);
  EXPECT_DOUBLE_EQ(NumberOf("(16 sqrt 3 sqr +)"), 13.0);
  EXPECT_DOUBLE_EQ(NumberOf("(4 inv)"), 0.25);
  EXPECT_DOUBLE_EQ(NumberOf("(1 exp ln)"), 1.0);
  EXPECT_DOUBLE_EQ(NumberOf("(1000 log10)"), 3.0);
  EXPECT_DOUBLE_EQ(NumberOf("(1 2 swap -)"), 1.0);
  EXPECT_DOUBLE_EQ(NumberOf("(3 rollup *)"), 9.0);
  EXPECT_DOUBLE_EQ(NumberOf("(3 4 rolldn)"), 3.0);
  EXPECT_DOUBLE_EQ(NumberOf("(PI)"), 3.14159265358979323846);
  // Degrees, with OpenDSS's own pi approximation 3.14159265359.
  EXPECT_NEAR(NumberOf("(30 sin)"), 0.5, 1e-11);
  EXPECT_NEAR(NumberOf("(60 cos)"), 0.5, 1e-11);
  EXPECT_NEAR(NumberOf("(45 tan)"), 1.0, 1e-11);
  EXPECT_NEAR(NumberOf("(1 atan)"), 45.0, 1e-9);
  EXPECT_NEAR(NumberOf("(1 -1 atan2)"), 135.0, 1e-9);
  EXPECT_NEAR(NumberOf("(0.5 asin)"), 30.0, 1e-9);
  EXPECT_EQ(NumberOf("(30 sin)"), std::sin(30 * 3.14159265359 / 180.0));

  for (const char* bad : {"abc", "", "1.2.3", "0x10", "inf", "nan", "1e", "e3", ".", "-", "1,5", "1e999"}) {
    const std::string message = ValueError(NumberOf, bad);
    EXPECT_NE(message.find("values.dss:7 (line.x): property 'p' = '" + std::string(bad) + "'"),
              std::string::npos)
        << bad << ": " << message;
  }
  for (const auto& [bad, detail] :
       std::vector<std::pair<const char*, const char*>>{{"(1 +)", "needs 2 operand(s)"},
                                                        {"(1 2)", "leaves 2 values"},
                                                        {"()", "leaves 0 values"},
                                                        {"(1 0 /)", "not finite"},
                                                        {"(-1 sqrt)", "not finite"},
                                                        {"(1 2 foo)", "'foo' is neither"},
                                                        {"(sqrt)", "needs 1 operand(s)"}}) {
    const std::string message = ValueError(NumberOf, bad);
    EXPECT_NE(message.find(detail), std::string::npos) << bad << ": " << message;
  }
}

TEST(OpenDssScript, ArraysRoundTrip) {
  const std::vector<double> one_two_three = {1, 2, 3};
  for (const char* text :
       {"[1, 2 3]", "(1 2 3)", "\"1 2 3\"", "'1,2,3'", "{1 ,2, 3}", "[ 1\t2  3 ]", "[1,2,3,]"}) {
    EXPECT_EQ(NumbersOf(text), one_two_three) << text;
  }
  EXPECT_EQ(NumbersOf("5"), (std::vector<double>{5}));
  EXPECT_EQ(NumbersOf("[]"), (std::vector<double>{}));
  EXPECT_EQ(NumbersOf("[(1 2 +) 4 '2 3 *']"), (std::vector<double>{3, 4, 6}));
  EXPECT_NE(ValueError(NumbersOf, "[1 | 2]").find("'|' separates matrix rows"), std::string::npos);
  EXPECT_NE(ValueError(NumbersOf, "[1 x 3]").find("'x' is not a decimal number"), std::string::npos);
  EXPECT_NE(ValueError(NumbersOf, "[1 (2 3]").find("'(' is not closed"), std::string::npos);

  EXPECT_EQ(StringsOf("[650.1 RG60.1]"), (std::vector<std::string>{"650.1", "RG60.1"}));
  EXPECT_EQ(StringsOf("(a, b)"), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(StringsOf("\"x y\""), (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(StringsOf("[wye 'Delta Connected']"), (std::vector<std::string>{"wye", "Delta Connected"}));
  EXPECT_EQ(StringsOf("SourceBus"), (std::vector<std::string>{"SourceBus"}));
}

TEST(OpenDssScript, Matrices) {
  const std::vector<std::vector<double>> symmetric = {{1, 2, 4}, {2, 3, 5}, {4, 5, 6}};
  EXPECT_EQ(MatrixOf("(1 | 2 3 | 4 5 6)"), symmetric);
  EXPECT_EQ(MatrixOf("[1|2 3|4 5 6 ]"), symmetric);
  EXPECT_EQ(MatrixOf("[1 2 4 | 2 3 5 | 4 5 6]"), symmetric);
  // A full matrix is kept as written, asymmetric or not.
  EXPECT_EQ(MatrixOf("(1 2 | 3 4)"), (std::vector<std::vector<double>>{{1, 2}, {3, 4}}));
  EXPECT_EQ(MatrixOf("[236]"), (std::vector<std::vector<double>>{{236}}));
  EXPECT_EQ(MatrixOf("(0 | (1 2 +) 4)"), (std::vector<std::vector<double>>{{0, 3}, {3, 4}}));
  for (const char* bad : {"(1 | 2 3 4)", "(1 2 | 3)", "[]", "(1 | 2 3 |)", "(1 2 3)"}) {
    const std::string message = ValueError(MatrixOf, bad);
    EXPECT_NE(message.find("neither a lower triangle"), std::string::npos) << bad << ": " << message;
  }
}

TEST(OpenDssScript, Booleans) {
  for (const char* yes : {"y", "Yes", "TRUE", "t", "\"yes\""}) EXPECT_TRUE(BoolOf(yes)) << yes;
  for (const char* no : {"n", "NO", "false", "F", "'n'"}) EXPECT_FALSE(BoolOf(no)) << no;
  for (const char* bad : {"1", "0", "maybe", ""}) {
    const std::string message = ValueError(BoolOf, bad);
    EXPECT_NE(message.find("yes or no expected"), std::string::npos) << bad << ": " << message;
  }
}

}  // namespace
}  // namespace vvc::grid::dss
