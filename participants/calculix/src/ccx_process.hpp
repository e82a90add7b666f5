#pragma once
// One run of CalculiX's ccx on an input deck: started in its own folder,
// watched against a time limit, and judged by what ccx itself says. ccx exits
// 0 after some of its errors ("*ERROR in readinput: cannot open file"), so its
// output is read for "*ERROR" whatever the exit status.
#include <filesystem>
#include <string>
#include <vector>

#include "obm/errors.hpp"

namespace obm::calculix {

// ccx failed: a non-zero exit, a signal, an "*ERROR" in its output, or a
// results file that cannot be read. The message quotes ccx.
class CcxError : public Error {
 public:
  using Error::Error;
};

struct CcxSettings {
  std::filesystem::path executable;  // resolved: an absolute path
  double timeout_seconds = 600;
};

struct CcxRun {
  std::string job;              // the deck is <folder>/<job>.inp
  std::filesystem::path folder;
  double seconds = 0;           // wall time of the run
  std::vector<std::string> warnings;  // ccx's "*WARNING" lines, with the card they name
};

// The executable `name`: a path (relative names resolve against `base`) or a
// program on PATH. A ConfigError naming `key` when there is none.
std::filesystem::path resolveExecutable(const std::string& name, const std::filesystem::path& base,
                                        const std::string& key);

// Runs `ccx -i job` in `folder` (stdout and stderr to <job>.log there). Throws
// CcxError on a failure (quoting ccx's "*ERROR" lines, or naming the signal),
// TimeoutError when ccx is still running after the time limit (it is killed).
// ccx dies with this process: a participant killed mid-run leaves no ccx behind.
CcxRun runCcx(const CcxSettings& settings, const std::filesystem::path& folder, const std::string& job);

// The "*ERROR" and "*WARNING" messages of a ccx output, each with the
// indented lines that continue it (the card image ccx quotes).
std::vector<std::string> ccxMessages(const std::string& output, const std::string& kind);

}  // namespace obm::calculix
