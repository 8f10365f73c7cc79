// Where the shipped data files (models/arm.xml, tools/plot.py) are found at run time.
#pragma once

#include <string>

namespace elbowcal {

// The first of these that exists, for a path relative to the data root ("models/arm.xml"):
//   $ELBOWCAL_DATA_DIR/relative;
//   <the executable's directory>/../share/elbowcal/relative (an installed elbowcal);
//   <the source tree>/relative (a build tree; the path is the one CMake configured).
// Returns the last candidate when none exists, so that the caller's message names a path.
std::string FindDataFile(const std::string& relative);

}  // namespace elbowcal
