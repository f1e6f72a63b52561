// Reader for MATPOWER case files (format version 2, plain numeric `.m` files
// as written by MATPOWER's savecase): baseMVA, bus, gen, branch and gencost.
//
// Comments (%) and other fields are skipped. Anything malformed (a matrix not
// closed, a row with the wrong number of columns, a non-numeric or NaN entry,
// a missing baseMVA/bus/branch, an unknown bus number, version 1) throws
// core::InputError with "<file>:<line>: <what>". The result is validated with
// ValidateNetwork, so an accepted case is always solvable in structure.
#pragma once

#include <string>

#include "vvc/grid/network.h"

namespace vvc::grid {

// Reads a case from disk. Throws core::IoError if the file cannot be read.
Network ReadMatpowerCase(const std::string& path);

// Parses case text; `source` names it in error messages.
Network ParseMatpowerCase(const std::string& text, const std::string& source);

// The network as MATPOWER case text (version 2: baseMVA, bus, gen, branch),
// every number printed exactly (17 significant digits), so that
// ParseMatpowerCase gives back the same buses, branches and generators.
// MATPOWER has no Volt-Var devices: they are not written (a comment lists
// their 0-based buses). Generator limits and ratings the reader ignores are
// written as MATPOWER's "unlimited" defaults.
std::string FormatMatpowerCase(const Network& network);
// Writes FormatMatpowerCase atomically. Throws core::IoError.
void WriteMatpowerCase(const Network& network, const std::string& path);

}  // namespace vvc::grid
