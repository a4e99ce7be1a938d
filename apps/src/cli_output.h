// How the command line writes to the terminal and prints JSON: one policy
// for every verb (docs/cli.md#exit-status-and-output).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "mocap/core/status.h"

namespace mocap::apps {

// Exit statuses of every verb.
inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 1;  // bad input, failed device, failed write
inline constexpr int kExitUsage = 2;  // the command line itself is wrong

// From here on, control bytes written to stderr (and to stdout when it is a
// terminal) are escaped as "\xNN": names from files and devices cannot send
// terminal escape sequences. Newlines, tabs and the carriage return of the
// live status line pass; a name holding a newline is escaped where it is
// formatted (SafeName).
void InstallSafeTerminalStreams();

// `name` (a file name, camera id, marker or joint name) for a message: every
// control byte escaped, newlines included.
std::string SafeName(std::string_view name);

// printf to std::cout (so that stdout's escaping applies to it too).
void PrintOut(const char* format, ...) __attribute__((format(printf, 1, 2)));

// "<command>: error: <status>" on stderr (command: "mocap capture");
// returns kExitError.
int Fail(std::string_view command, const Status& status);

// `document` on stdout as JSON (valid UTF-8 whatever the strings held); on
// stderr, "<command>: note: ..." when strings had to be repaired.
void PrintJson(const nlohmann::json& document, std::string_view command);

// `document` as the text of a JSON file, with the same note on stderr.
std::string JsonFileText(const nlohmann::json& document, std::string_view command);

}  // namespace mocap::apps
