#include "cli_args.h"

#include <algorithm>
#include <iostream>
#include <string>
#include <vector>

#include "cli_output.h"
#include "mocap/core/file_io.h"

namespace mocap::apps {
namespace {

// Set when an input check failed: CLI11 reports it as a validation error,
// but a missing file is the user's data, not the command line's shape.
bool g_input_error = false;

std::size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

// For `mocap simulat`: CLI11 would say only "A subcommand is required".
// Walks the verbs given; returns false after printing the nearest verb when
// a word stands where a verb must.
bool CheckVerbs(CLI::App& app, int argc, char** argv) {
  CLI::App* level = &app;
  std::string path = "mocap";
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    if (word.empty() || word[0] == '-') return true;  // options: CLI11 checks them
    const auto subcommands = level->get_subcommands([](CLI::App*) { return true; });
    if (subcommands.empty() || level->get_require_subcommand_min() == 0) return true;
    CLI::App* next = nullptr;
    std::string nearest;
    std::size_t best = std::string::npos;
    std::vector<std::string> names;
    for (CLI::App* sub : subcommands) {
      if (sub->check_name(word)) next = sub;
      names.push_back(sub->get_name());
      const std::size_t d = EditDistance(word, sub->get_name());
      if (d < best) best = d, nearest = sub->get_name();
    }
    if (next == nullptr) {
      std::cerr << path << ": unknown command '" << SafeName(word) << "'";
      if (best <= std::max<std::size_t>(2, nearest.size() / 3)) std::cerr << "; did you mean '" << nearest << "'?";
      std::sort(names.begin(), names.end());
      std::cerr << "\n" << path << " commands:";
      for (const std::string& name : names) std::cerr << " " << name;
      std::cerr << "\nRun with --help for more information.\n";
      return false;
    }
    level = next;
    path += " " + next->get_name();
  }
  return true;
}

CLI::Validator MakeInputValidator(bool folder) {
  return CLI::Validator(
      [folder](std::string& value) -> std::string {
        if (folder) {
          std::error_code ec;
          if (std::filesystem::is_directory(value, ec)) return "";
          g_input_error = true;
          return std::filesystem::exists(value, ec) ? value + ": not a folder" : value + ": no such folder";
        }
        const Status status = CheckInputFile(value);
        if (status.ok()) return "";
        g_input_error = true;
        return SafeName(status.message());
      },
      folder ? "FOLDER" : "FILE");
}

}  // namespace

const CLI::Validator& InputFile() {
  static const CLI::Validator validator = MakeInputValidator(false);
  return validator;
}

const CLI::Validator& InputFolder() {
  static const CLI::Validator validator = MakeInputValidator(true);
  return validator;
}

int RunCommandLine(CLI::App& app, int argc, char** argv, const int& verb_exit_code) {
  if (!CheckVerbs(app, argc, argv)) return kExitUsage;
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "mocap: error: " << SafeName(e.what()) << "\n";
    // A missing or unreadable input file is the data's fault, not the
    // command line's: an error, like a file that fails to parse.
    if (g_input_error && dynamic_cast<const CLI::ValidationError*>(&e) != nullptr) return kExitError;
    std::cerr << "Run with --help for more information.\n";
    return kExitUsage;
  }
  // Verbs return 0, 1 or 2; anything else is folded into 1 so that the
  // documented statuses are the only ones.
  if (verb_exit_code == kExitOk || verb_exit_code == kExitUsage) return verb_exit_code;
  return kExitError;
}

}  // namespace mocap::apps
