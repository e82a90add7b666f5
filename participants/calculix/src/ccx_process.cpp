#include "ccx_process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include "obm/log.hpp"

namespace obm::calculix {
namespace {

bool isExecutableFile(const std::filesystem::path& path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec) && ::access(path.c_str(), X_OK) == 0;
}

std::string readWhole(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

// The last non-empty lines of a text, for a failure that ccx did not explain.
std::string lastLines(const std::string& text, size_t count) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.find_first_not_of(" \t\r") != std::string::npos) lines.push_back(line);
  std::string tail;
  for (size_t i = lines.size() > count ? lines.size() - count : 0; i < lines.size(); ++i)
    tail += (tail.empty() ? "" : " | ") + lines[i].substr(lines[i].find_first_not_of(" \t"));
  return tail.empty() ? "(no output)" : tail;
}

std::string joined(const std::vector<std::string>& messages, size_t at_most) {
  std::string text;
  for (size_t i = 0; i < messages.size() && i < at_most; ++i) text += (i ? "; " : "") + messages[i];
  if (messages.size() > at_most) text += "; and " + std::to_string(messages.size() - at_most) + " more";
  return text;
}

}  // namespace

std::filesystem::path resolveExecutable(const std::string& name, const std::filesystem::path& base,
                                        const std::string& key) {
  if (name.find('/') != std::string::npos) {
    std::filesystem::path path = std::filesystem::path(name).is_absolute() ? std::filesystem::path(name) : base / name;
    if (!isExecutableFile(path)) throw ConfigError(key + ": '" + path.string() + "' is not an executable file");
    return std::filesystem::absolute(path);
  }
  const char* search = std::getenv("PATH");
  std::istringstream folders(search ? search : "");
  for (std::string folder; std::getline(folders, folder, ':');) {
    std::filesystem::path path = std::filesystem::path(folder.empty() ? "." : folder) / name;
    if (isExecutableFile(path)) return std::filesystem::absolute(path);
  }
  throw ConfigError(key + ": '" + name + "' not found on PATH (Debian's package calculix-ccx installs ccx; "
                    "scripts/install-deps.sh installs it)");
}

std::vector<std::string> ccxMessages(const std::string& output, const std::string& kind) {
  // ccx writes " *ERROR in <routine>: <text>" and continues the message on
  // indented lines (the card image it could not read) up to a blank line.
  // Its continuation lines are indented deeper than the message itself.
  std::vector<std::string> messages;
  std::istringstream in(output);
  std::string line;
  size_t message_indent = std::string::npos;  // npos: not inside a message
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t start = line.find_first_not_of(' ');
    if (start == std::string::npos) {
      message_indent = std::string::npos;
      continue;
    }
    const std::string text = line.substr(start);
    if (text.rfind(kind, 0) == 0) {
      messages.push_back(text);
      message_indent = start;
    } else if (message_indent != std::string::npos && start > message_indent) {
      messages.back() += " " + text;
    } else {
      message_indent = std::string::npos;
    }
  }
  return messages;
}

CcxRun runCcx(const CcxSettings& settings, const std::filesystem::path& folder, const std::string& job) {
  CcxRun run;
  run.job = job;
  run.folder = folder;
  const std::filesystem::path log_file = folder / (job + ".log");
  // Everything the child needs, made before fork(): after it, in a process
  // with threads (heartbeats), only async-signal-safe calls are allowed.
  const std::string program = settings.executable.string();
  const std::string folder_text = folder.string(), log_text = log_file.string();
  std::vector<std::string> arguments = {program, "-i", job};
  std::vector<char*> argv;
  for (std::string& a : arguments) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();

  const auto started = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) throw CcxError("cannot start ccx: fork failed: " + std::string(std::strerror(errno)));
  if (pid == 0) {
    // ccx dies with the participant, and in its own process group so that a
    // timeout kills whatever it started.
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    ::setpgid(0, 0);
    // ccx gets default signals: what this process ignores or blocks (the
    // launcher hands it SIGINT ignored) would pass through exec.
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    for (int s : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGPIPE}) ::signal(s, SIG_DFL);
    if (::chdir(folder_text.c_str()) != 0) ::_exit(126);
    const int out = ::open(log_text.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (out < 0) ::_exit(126);
    ::dup2(out, STDOUT_FILENO);
    ::dup2(out, STDERR_FILENO);
    ::close(out);
    const int null = ::open("/dev/null", O_RDONLY);
    if (null >= 0) ::dup2(null, STDIN_FILENO);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also here: whichever runs first, the group exists before a kill

  int status = 0;
  const auto limit = std::chrono::duration<double>(settings.timeout_seconds);
  for (;;) {
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (done < 0 && errno != EINTR) throw CcxError("lost the ccx process: " + std::string(std::strerror(errno)));
    if (std::chrono::steady_clock::now() - started > limit) {
      ::kill(-pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      std::ostringstream out;
      out << "ccx (" << job << ".inp in " << folder.string() << ") was still running after the time limit of "
          << settings.timeout_seconds << " s ([calculix] timeout) and was killed; its last output: "
          << lastLines(readWhole(log_file), 3);
      throw TimeoutError(out.str());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  const std::string output = readWhole(log_file);
  const std::string where = job + ".inp in " + folder.string();
  if (WIFSIGNALED(status)) {
    const int signal = WTERMSIG(status);
    std::ostringstream out;
    out.precision(3);
    out << "ccx (" << where << ") was killed by signal " << signal << " (" << ::strsignal(signal) << ") after "
        << run.seconds << " s; its last output: " << lastLines(output, 3);
    throw CcxError(out.str());
  }
  const int exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (exit_status == 127 && output.empty())
    throw CcxError("could not execute " + program + " in " + folder.string());
  const std::vector<std::string> errors = ccxMessages(output, "*ERROR");
  if (!errors.empty())
    throw CcxError("ccx rejected " + where + " (exit status " + std::to_string(exit_status) +
                   "): " + joined(errors, 3) + " (the whole output: " + log_file.string() + ")");
  if (exit_status != 0)
    throw CcxError("ccx (" + where + ") failed with exit status " + std::to_string(exit_status) +
                   "; its last output: " + lastLines(output, 3) + " (the whole output: " + log_file.string() + ")");
  run.warnings = ccxMessages(output, "*WARNING");
  return run;
}

}  // namespace obm::calculix
