#pragma once
// The small `key=value` text files the processes share (CURVE key files, the coordinator's
// endpoint file): one reader for their lines, one style of message ("FILE: line N: why").

#include <filesystem>
#include <functional>
#include <istream>
#include <string>

#include "common/status.hpp"

namespace galimo::wire {

// "FILE: what".
Status FileError(const std::filesystem::path& file, const std::string& what);

// Reads `in` line by line: empty lines and '#' comments skipped, every other line `key=value`
// handed to `take`, which returns false for a key it does not know. Errors name the file and the
// line: no '=', or "unknown <noun> 'key'".
Status ReadKeyValueLines(std::istream& in, const std::filesystem::path& file, const std::string& noun,
                         const std::function<bool(const std::string& key, const std::string& value)>& take);

}  // namespace galimo::wire
