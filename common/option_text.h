// Options named in messages. The libraries name an option that would change an outcome as a
// token in braces, written as the CLI spells it: "{--carrying-range}", "{--gyro-heading on}",
// "{--format generic --time-scale 0.001}". Each front end renders the tokens in its own words
// before a user sees them: the CLI as its flags, Python as its keyword arguments
// (carrying_range, gyro_heading="on", reference=False for --no-reference, drop_glitches=True for
// a switch). A C++ caller reads the tokens as they are, or renders them too.
#pragma once

#include <string>

namespace elbowcal {

enum class Frontend { kCli, kPython };

// `message` with every {--...} token rendered for the front end (other braces left alone).
std::string RenderOptions(const std::string& message, Frontend frontend);

}  // namespace elbowcal
