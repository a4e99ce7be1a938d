#include "analysis_commands.h"

namespace mocap::apps {

void AddAnalysisCommands(CLI::App& app, int* exit_code) {
  AddDbCommand(app, exit_code);
  AddIndexCommand(app, exit_code);
  AddRecognizeCommand(app, exit_code);
  AddSearchCommand(app, exit_code);
}

}  // namespace mocap::apps
