#pragma once
// The architecture rules of docs/design.md ("Layers"), checked on the include lines of every source
// file: an include may only reach a folder the including folder is allowed to use, the including
// target must name the target that owns the header among its CMake dependencies, pure folders
// include no I/O, logging, clock or serialisation headers, and every source file belongs to a
// target. The checker is a pure function of the targets and the file contents, so the tests can
// feed it a tree with a deliberate violation.

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace galimo::architecture {

// One line of the build tree's galimo_targets.txt: "name|folder|file,file,...|dep,dep,...".
struct Target {
  std::string name;
  std::string folder;             // relative to the source root, e.g. "worker/frontend"
  std::vector<std::string> files;  // relative to the folder
  std::set<std::string> deps;      // direct galimo_* dependencies
};

std::vector<Target> ParseManifest(const std::string& text);

// The folders a folder may include (besides itself), and whether it is pure. Folders under tests/
// may include anything (they still must declare their dependencies).
struct Layer {
  std::set<std::string> may_include;
  bool pure = false;
};
const std::map<std::string, Layer>& Layers();

// Reads a file relative to the source root; nullopt if it does not exist.
using FileReader = std::function<std::optional<std::string>(const std::string& path)>;

// Every violation as "<file>: <what>". `all_sources` lists every .cpp/.hpp of the tree (relative
// paths), so files that belong to no target are found.
std::vector<std::string> CheckArchitecture(const std::vector<Target>& targets,
                                           const std::map<std::string, Layer>& layers,
                                           const std::vector<std::string>& all_sources,
                                           const FileReader& read);

}  // namespace galimo::architecture
