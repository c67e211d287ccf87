// Runs the facework binary for the CLI tests, as a user would from a shell.
#ifndef FACEWORK_TESTS_CLI_CLI_TEST_UTIL_H_
#define FACEWORK_TESTS_CLI_CLI_TEST_UTIL_H_

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

#ifndef FACEWORK_BINARY
#error "FACEWORK_BINARY must name the facework executable (see tests/cli/CMakeLists.txt)"
#endif

namespace facework {

// What one run of the facework binary printed and how it ended.
struct RunResult {
  int status = -1;  // exit status; -1 if it could not start or did not exit normally
  std::string out;  // stdout and stderr, in order
};

// Runs `facework <args>` through the shell, stderr merged into stdout. args
// is pasted into the command line as is: quote what the shell must not split.
inline RunResult RunFacework(const std::string& args) {
  const std::string command = std::string(FACEWORK_BINARY) + " " + args + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  RunResult r;
  if (!pipe) return r;
  std::array<char, 4096> buffer;
  size_t n;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) r.out.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// The number of lines of text, that is of its '\n' characters (an error is
// one line).
inline int Lines(const std::string& text) {
  int lines = 0;
  for (const char c : text) lines += c == '\n';
  return lines;
}

}  // namespace facework

#endif  // FACEWORK_TESTS_CLI_CLI_TEST_UTIL_H_
