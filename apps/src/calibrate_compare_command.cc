// `mocap calibrate compare`: camera centre and orientation differences of a
// rig against a reference rig, after the best alignment.
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "calibrate_command.h"
#include "cli_args.h"
#include "cli_output.h"
#include "mocap/calib/rig.h"
#include "mocap/calib/rig_compare.h"

namespace mocap::apps {
namespace {

struct CompareArgs {
  std::string rig;
  std::string reference;
  std::string align = "rigid";
  bool json = false;
};

Status RunCompare(const CompareArgs& args) {
  MOCAP_ASSIGN_OR_RETURN(const calib::Rig rig, calib::ReadRig(args.rig));
  MOCAP_ASSIGN_OR_RETURN(const calib::Rig reference, calib::ReadRig(args.reference));
  const std::optional<calib::RigAlignment> alignment = calib::ParseRigAlignment(args.align);
  if (!alignment) return InvalidArgumentError("--align '" + args.align + "' is not known");
  MOCAP_ASSIGN_OR_RETURN(const calib::RigComparison comparison,
                         calib::CompareRigs(rig, reference, *alignment, args.reference));
  if (args.json) {
    PrintJson(calib::RigComparisonJson(comparison), "mocap calibrate");
  } else {
    std::cout << calib::RigComparisonText(comparison);
  }
  return Status::Ok();
}

}  // namespace

void AddCalibrateCompareCommand(CLI::App& calibrate, int* exit_code) {
  auto compare = std::make_shared<CompareArgs>();
  CLI::App* compare_cmd = calibrate.add_subcommand(
      "compare",
      "Camera centre and orientation differences between a rig and a reference rig (the "
      "simulator's truth, or an earlier calibration)");
  compare_cmd->add_option("rig", compare->rig, "rig file")->required()->check(InputFile());
  compare_cmd->add_option("reference", compare->reference, "reference rig file")
      ->required()
      ->check(InputFile());
  compare_cmd
      ->add_option(
          "--align", compare->align,
          "none (same world frame), rigid (best rotation + translation) or similarity (and scale)")
      ->check(CLI::IsMember({"none", "rigid", "similarity"}))
      ->capture_default_str();
  compare_cmd->add_flag("--json", compare->json, "print the figures as JSON");
  compare_cmd->callback([compare, exit_code] {
    const Status s = RunCompare(*compare);
    *exit_code = s.ok() ? 0 : Fail("mocap calibrate compare", s);
  });
}

}  // namespace mocap::apps
