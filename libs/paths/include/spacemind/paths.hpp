// Where SpaceMind finds its data and configuration at run time (never a path fixed at compile time):
// the SpaceMind home is the folder holding config/, skills/ and deployment/.
//   1. $SPACEMIND_HOME, when set;
//   2. <folder of the running program>/../share/spacemind: the install tree (cmake --install), and
//      the build tree, where the build links build/share/spacemind/* to the sources.
// So an installed or moved tree runs from any working directory, and a source checkout runs from
// its build folder.
#pragma once

#include <string>

namespace sm::paths {

// The home, resolved once. Throws std::runtime_error saying what was tried when neither candidate
// holds config/manifest.json.
const std::string& home();
// The folder of the running program (from /proc/self/exe).
const std::string& program_dir();

std::string config_file(const std::string& relative);  // <home>/config/<relative>
std::string skills_dir();                              // <home>/skills
std::string deployment_dir();                          // <home>/deployment
std::string profiles_dir();                            // <home>/deployment/profiles
// A param that names a file or folder: empty -> the shipped default (<home>/<relative_default>),
// anything else is used as given.
std::string or_default(const std::string& value, const std::string& relative_default);

}  // namespace sm::paths
