// The include direction of the whole tree (docs/design.md, "Layers"), checked against the CMake
// targets the build recorded in galimo_targets.txt, and the checker itself on small trees with one
// deliberate violation each.

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "tests/architecture/architecture_check.hpp"

namespace galimo::architecture {
namespace {

namespace fs = std::filesystem;

std::optional<std::string> ReadText(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return std::nullopt;
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::string> SourcesOfTree(const fs::path& root) {
  std::vector<std::string> sources;
  for (const char* top : {"common", "proto", "synth", "coordinator", "worker", "cli", "tests"}) {
    for (const auto& entry : fs::recursive_directory_iterator(root / top)) {
      const std::string extension = entry.path().extension().string();
      if (entry.is_regular_file() && (extension == ".cpp" || extension == ".hpp")) {
        sources.push_back(fs::relative(entry.path(), root).generic_string());
      }
    }
  }
  return sources;
}

TEST(Architecture, EveryIncludeOfTheTreeFollowsTheLayersAndTheDeclaredDependencies) {
  const std::optional<std::string> manifest =
      ReadText(fs::path(GALIMO_BUILD_DIR) / "galimo_targets.txt");
  ASSERT_TRUE(manifest) << "no galimo_targets.txt in " << GALIMO_BUILD_DIR << " (configure first)";
  const std::vector<Target> targets = ParseManifest(*manifest);
  ASSERT_GT(targets.size(), 15u);
  const fs::path root = GALIMO_SOURCE_DIR;
  const std::vector<std::string> violations = CheckArchitecture(
      targets, Layers(), SourcesOfTree(root),
      [&root](const std::string& path) { return ReadText(root / path); });
  std::string all;
  for (const std::string& violation : violations) all += "\n  " + violation;
  EXPECT_TRUE(violations.empty()) << violations.size() << " violation(s):" << all;
}

// A tiny tree: a pure worker stage, a coordinator, and the files of each.
struct Tree {
  std::vector<Target> targets = {
      {"galimo_common", "common", {"status.hpp"}, {}},
      {"galimo_frontend", "worker/frontend", {"tracker.cpp", "tracker.hpp"}, {"galimo_common"}},
      {"galimo_coordinator", "coordinator/service", {"job.cpp", "job.hpp"}, {"galimo_common"}},
  };
  std::map<std::string, std::string> files = {
      {"common/status.hpp", "#pragma once\n"},
      {"worker/frontend/tracker.hpp", "#pragma once\n#include \"common/status.hpp\"\n"},
      {"worker/frontend/tracker.cpp", "#include \"worker/frontend/tracker.hpp\"\n#include <vector>\n"},
      {"coordinator/service/job.hpp", "#pragma once\n#include <zmq.hpp>\n"},
      {"coordinator/service/job.cpp", "#include \"coordinator/service/job.hpp\"\n"},
  };
  std::map<std::string, Layer> layers = {
      {"common", {{}, true}},
      {"worker/frontend", {{"common"}, true}},
      {"coordinator/service", {{"common"}, false}},
  };

  std::vector<std::string> Check() const {
    std::vector<std::string> sources;
    for (const auto& [path, text] : files) sources.push_back(path);
    return CheckArchitecture(targets, layers, sources,
                             [this](const std::string& path) -> std::optional<std::string> {
                               auto it = files.find(path);
                               if (it == files.end()) return std::nullopt;
                               return it->second;
                             });
  }
};

TEST(ArchitectureCheck, ACleanTreeHasNoViolations) { EXPECT_TRUE(Tree().Check().empty()); }

TEST(ArchitectureCheck, AnIncludeAgainstTheLayersIsReported) {
  Tree tree;
  tree.files["worker/frontend/tracker.cpp"] += "#include \"coordinator/service/job.hpp\"\n";
  tree.targets[1].deps.insert("galimo_coordinator");  // declared, but still the wrong direction
  const std::vector<std::string> violations = tree.Check();
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_NE(violations[0].find("worker/frontend/tracker.cpp"), std::string::npos);
  EXPECT_NE(violations[0].find("layer worker/frontend may not use coordinator/service"),
            std::string::npos);
}

TEST(ArchitectureCheck, AnUndeclaredDependencyIsReported) {
  Tree tree;
  tree.targets[1].deps.clear();
  const std::vector<std::string> violations = tree.Check();
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_NE(violations[0].find("does not name galimo_common in its CMake DEPS"), std::string::npos);
}

TEST(ArchitectureCheck, IoInPureCodeIsReportedButNotInGlue) {
  Tree tree;
  tree.files["worker/frontend/tracker.cpp"] += "#include <fstream>\n";
  const std::vector<std::string> violations = tree.Check();  // job.hpp's <zmq.hpp> is glue: fine
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_NE(violations[0].find("pure code includes <fstream>"), std::string::npos);
}

TEST(ArchitectureCheck, AFileOfNoTargetAndAStaleIncludeAreReported) {
  Tree tree;
  tree.files["worker/frontend/orphan.cpp"] = "#include \"worker/frontend/gone.hpp\"\n";
  const std::vector<std::string> violations = tree.Check();
  ASSERT_EQ(violations.size(), 1u);
  EXPECT_NE(violations[0].find("orphan.cpp: belongs to no CMake target"), std::string::npos);
  tree.targets[1].files.push_back("orphan.cpp");
  const std::vector<std::string> stale = tree.Check();
  ASSERT_EQ(stale.size(), 1u);
  EXPECT_NE(stale[0].find("which no target owns"), std::string::npos);
}

TEST(ArchitectureCheck, ManifestLinesParse) {
  const std::vector<Target> targets =
      ParseManifest("galimo_a|common/a|a.cpp,a.hpp|galimo_common\ngalimo_common|common||\n");
  ASSERT_EQ(targets.size(), 2u);
  EXPECT_EQ(targets[0].folder, "common/a");
  EXPECT_EQ(targets[0].files, (std::vector<std::string>{"a.cpp", "a.hpp"}));
  EXPECT_EQ(targets[0].deps, (std::set<std::string>{"galimo_common"}));
  EXPECT_TRUE(targets[1].files.empty());
}

}  // namespace
}  // namespace galimo::architecture
