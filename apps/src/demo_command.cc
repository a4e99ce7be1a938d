// `mocap demo`: the whole session on the simulator, each stage run as the
// `mocap` subcommand a user would type (so the demo exercises exactly what
// the README documents), ending with a report of every stage's figures.
#include <fmt/format.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "mocap/core/analysis/evaluation.h"
#include "mocap/core/analysis/labels.h"
#include "mocap/core/file_io.h"
#include "mocap/core/htr.h"
#include "mocap/core/status.h"
#include "reconstruct_command.h"

namespace mocap::apps {
namespace {

constexpr const char* kRecognitionMethod = "symbols";

namespace fs = std::filesystem;

struct DemoArgs {
  std::string out = "out/demo";
  double performer_s = 0.0;  // 0: the whole routine
  double wand_s = 25.0;
  double lframe_s = 5.0;
  unsigned seed = 1;
  std::string sync = "hardware";
};

std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class Demo {
 public:
  Demo(DemoArgs args, std::string self) : args_(std::move(args)), self_(std::move(self)) {}

  // Runs `mocap <arguments>`; stdout to logs/<name>.out, stderr to
  // logs/<name>.log. Fails naming the step and showing the log's end.
  Result<std::string> Step(const std::string& name, const std::string& what,
                           const std::vector<std::string>& arguments) {
    ++step_;
    std::cout << fmt::format("[{}] {} ...", step_, what) << std::flush;
    const fs::path out = logs_ / (name + ".out");
    const fs::path log = logs_ / (name + ".log");
    std::string command = Quote(self_);
    for (const std::string& a : arguments) command += " " + Quote(a);
    command += " > " + Quote(out.string()) + " 2> " + Quote(log.string());
    const auto started = std::chrono::steady_clock::now();
    const int status = std::system(command.c_str());
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    timings_.emplace_back(what, seconds);
    if (status != 0) {
      std::cout << " FAILED\n";
      std::string tail = ReadText(log);
      if (tail.size() > 2000) tail = tail.substr(tail.size() - 2000);
      return InternalError(fmt::format("demo step '{}' failed (exit {}): mocap {}\n{}", what,
                                       WIFEXITED(status) ? WEXITSTATUS(status) : -1,
                                       fmt::join(arguments, " "), tail));
    }
    std::cout << fmt::format(" {:.1f} s\n", seconds);
    return ReadText(out);
  }

  Result<nlohmann::json> JsonStep(const std::string& name, const std::string& what,
                                  const std::vector<std::string>& arguments) {
    auto text = Step(name, what, arguments);
    if (!text.ok()) return text.status();
    auto json = nlohmann::json::parse(text.value(), nullptr, false);
    if (json.is_discarded()) {
      return InternalError("demo step '" + what + "' printed no JSON (see " +
                           (logs_ / (name + ".out")).string() + ")");
    }
    return json;
  }

  int Run();

 private:
  std::string Dir(const std::string& name) const { return (root_ / name).string(); }

  DemoArgs args_;
  std::string self_;
  fs::path root_;
  fs::path logs_;
  int step_ = 0;
  std::vector<std::pair<std::string, double>> timings_;
};

// The intervals `mocap recognize --json` printed, `offset` frames later
// (into the truth's frames).
analysis::Recognition PrintedRecognition(const nlohmann::json& printed, int offset) {
  analysis::Recognition recognition;
  for (const auto& i : printed["intervals"]) {
    recognition.intervals.push_back(
        {{i["start_frame"].get<int>() + offset, i["end_frame"].get<int>() + 1 + offset},
         i["label"].get<std::string>()});
  }
  return recognition;
}

int Demo::Run() {
  root_ = args_.out;
  std::error_code ec;
  if (fs::exists(root_) && !fs::is_empty(root_, ec)) {
    std::cerr << "mocap demo: error: " << root_.string()
              << " exists and is not empty; nothing recorded is overwritten: remove it or pass "
                 "another --out\n";
    return 1;
  }
  logs_ = root_ / "logs";
  fs::create_directories(logs_, ec);
  if (ec) {
    std::cerr << "mocap demo: error: cannot create " << logs_.string() << ": " << ec.message()
              << "\n";
    return 1;
  }
  const std::string seed = std::to_string(args_.seed);
  const std::string fail_prefix = "mocap demo: error: ";
  auto fail = [&](const Status& s) {
    std::cerr << fail_prefix << s.message() << "\n";
    return 1;
  };
  std::cout << fmt::format(
      "mocap demo: a six-camera session on the simulator into {} (no hardware)\n", root_.string());

  // 1. Calibration: wand wave, then the L-frame, each filmed through the
  // capture pipeline (rendered frames -> marker detection -> sync).
  const std::string wand_s = fmt::format("{:g}", args_.wand_s);
  const std::string lframe_s = fmt::format("{:g}", args_.lframe_s);
  for (const auto& [scene, seconds] : {std::pair{"wand", wand_s}, std::pair{"lframe", lframe_s}}) {
    auto made =
        Step(std::string("sim_") + scene, std::string("simulator: ") + scene + " props and truth",
             {"simulate", "--default-rig", "--scene", scene, "--seconds", seconds, "--seed", seed,
              "--no-frames", "--out", Dir(std::string("sim_") + scene)});
    if (!made.ok()) return fail(made.status());
    auto captured = Step(
        std::string("capture_") + scene,
        std::string("capture: ") + seconds + " s " + scene + " through the pipeline",
        {"capture", "--default-rig", "--source", "sim", "--scene", scene, "--duration", seconds,
         "--seed", seed, "--fast", "--quiet", "--out", Dir(std::string("capture_") + scene)});
    if (!captured.ok()) return fail(captured.status());
  }
  auto wand = JsonStep("calibrate_wand", "calibrate: wand bundle adjustment",
                       {"calibrate", "wand", "--take", Dir("capture_wand"), "--wand",
                        Dir("sim_wand") + "/wand.yaml", "--json", "-o", Dir("rig_wand.yaml")});
  if (!wand.ok()) return fail(wand.status());
  auto floor = JsonStep(
      "calibrate_floor", "calibrate: floor from the L-frame",
      {"calibrate", "floor", "--take", Dir("capture_lframe"), "--rig", Dir("rig_wand.yaml"),
       "--lframe", Dir("sim_lframe") + "/lframe.yaml", "--json", "-o", Dir("rig.yaml")});
  if (!floor.ok()) return fail(floor.status());
  auto compare = JsonStep("compare_rig", "calibrate: compare with the true rig",
                          {"calibrate", "compare", Dir("rig.yaml"), Dir("sim_wand") + "/rig.yaml",
                           "--align", "none", "--json"});
  if (!compare.ok()) return fail(compare.status());

  // 2. The performer: truth from the simulator, the take from the pipeline.
  std::vector<std::string> duration;
  if (args_.performer_s > 0) duration = {fmt::format("{:g}", args_.performer_s)};
  std::vector<std::string> sim_perf = {
      "simulate", "--default-rig", "--scene", "performer",         "--seed", seed, "--sync",
      args_.sync, "--no-frames",   "--out",   Dir("sim_performer")};
  if (!duration.empty()) sim_perf.insert(sim_perf.end(), {"--seconds", duration[0]});
  if (auto s =
          Step("sim_performer", "simulator: calisthenics routine truth and marker set", sim_perf);
      !s.ok()) {
    return fail(s.status());
  }
  const std::string performer_s = duration.empty() ? "1000" : duration[0];
  auto captured = Step("capture_performer", "capture: the routine through the pipeline",
                       {"capture", "--default-rig", "--source", "sim", "--scene", "performer",
                        "--duration", performer_s, "--seed", seed, "--sync", args_.sync, "--fast",
                        "--quiet", "--out", Dir("capture_performer")});
  if (!captured.ok()) return fail(captured.status());

  // 3. Reconstruction with the calibrated rig, and its accuracy.
  auto reconstruction =
      JsonStep("reconstruct", "reconstruct: labelled markers, skeleton (HTR, C3D, TRC)",
               {"reconstruct", "--take", Dir("capture_performer"), "--rig", Dir("rig.yaml"),
                "--markerset", Dir("sim_performer") + "/markerset.yaml", "-o", Dir("performer.htr"),
                "--c3d", Dir("performer.c3d"), "--trc", Dir("performer.trc"), "--json"});
  if (!reconstruction.ok()) return fail(reconstruction.status());
  auto evaluation =
      JsonStep("evaluate", "evaluate: against the simulator's truth",
               {"evaluate", "reconstruction", "--take", Dir("sim_performer"), "--result",
                Dir("performer.c3d"), "--motion", Dir("performer.htr"), "--json"});
  if (!evaluation.ok()) return fail(evaluation.status());

  // 4. The analysis core: a library from another performance of the
  // routine (another seed: other speeds and amplitudes), then recognition of
  // the reconstructed take's exercises. The symbol-sequence method: on
  // this routine the default nearest-reference method misses the arm
  // exercises and the trunk twist (54% of frames against 97%).
  const std::string training_seed = std::to_string(args_.seed + 1000);
  if (auto s =
          Step("sim_training", "simulator: a training performance (seed " + training_seed + ")",
               {"simulate", "--default-rig", "--scene", "performer", "--seed", training_seed,
                "--no-frames", "--out", Dir("sim_training")});
      !s.ok()) {
    return fail(s.status());
  }
  auto db =
      JsonStep("db_build", "analysis: motion library from the training performance",
               {"db", "build", "--db", Dir("exercises.db"), Dir("sim_training") + "/motion.htr",
                "--labels-csv", Dir("sim_training") + "/labels.csv", "--json"});
  if (!db.ok()) return fail(db.status());
  auto recognised = JsonStep("recognize", "analysis: recognise the reconstructed exercises",
                             {"recognize", "--db", Dir("exercises.db"), Dir("performer.htr"),
                              "--method", kRecognitionMethod, "--json"});
  if (!recognised.ok()) return fail(recognised.status());
  auto baseline =
      JsonStep("recognize_truth", "analysis: the same on the true motion",
               {"recognize", "--db", Dir("exercises.db"), Dir("sim_performer") + "/motion.htr",
                "--method", kRecognitionMethod, "--json"});
  if (!baseline.ok()) return fail(baseline.status());

  // The report.
  auto true_motion = ReadHtr(root_ / "sim_performer" / "motion.htr");
  if (!true_motion.ok()) return fail(true_motion.status());
  const int frames = true_motion->motion.num_frames();
  auto labels = analysis::ReadLabelCsv(root_ / "sim_performer" / "labels.csv", frames);
  if (!labels.ok()) return fail(labels.status());
  const analysis::Recognition solved =
      PrintedRecognition(recognised.value(), evaluation.value()["frame_offset"].get<int>());
  const analysis::Recognition truth = PrintedRecognition(baseline.value(), 0);
  const std::map<std::string, double> solved_by_label =
      analysis::FrameAccuracyByLabel(solved, *labels, frames);
  const std::map<std::string, double> truth_by_label =
      analysis::FrameAccuracyByLabel(truth, *labels, frames);
  const nlohmann::json& w = wand.value();
  const nlohmann::json& c = compare.value();
  const nlohmann::json& r = reconstruction.value();
  const nlohmann::json& e = evaluation.value();
  std::string report = "# mocap demo report\n\n";
  report += fmt::format(
      "Simulated six-camera session, seed {}, {} sync; every stage as the `mocap` "
      "command it names (logs in `logs/`).\n\n",
      args_.seed, args_.sync);
  report += "| stage | figure |\n|---|---|\n";
  report += fmt::format(
      "| calibration (wand, {} s) | reprojection RMS {:.3f} px, mean ray error {:.3f} mm, grade {} "
      "|\n",
      wand_s, w.value("rms_reprojection_px", 0.0), w.value("mean_ray_error_mm", 0.0),
      w.value("grade", std::string("?")));
  report += fmt::format(
      "| calibration vs true rig (after the floor) | worst camera centre {:.3f} mm, orientation "
      "{:.4f} deg |\n",
      c.value("worst_centre_error_mm", 0.0), c.value("worst_angle_error_deg", 0.0));
  report +=
      fmt::format("| floor (L-frame, {} s) | fit RMS {:.3f} mm over {} frames |\n", lframe_s,
                  floor.value().value("fit_rms_mm", 0.0), floor.value().value("frames_used", 0));
  report += fmt::format("| capture | {} |\n", [&] {
    std::string line = captured.value();
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    const auto nl = line.rfind('\n');
    return nl == std::string::npos ? line : line.substr(nl + 1);
  }());
  report += fmt::format(
      "| reconstruction | {} frames, {} labelled points, {} unlabelled, {} tracks, {:.1f} s |\n",
      r.value("frames", 0), r.value("labelled_points", 0), r.value("unlabelled_points", 0),
      r.value("tracks", 0), r.value("seconds", 0.0));
  report += fmt::format("| 3-D marker error | RMS {:.3f} mm (95% {:.3f}, max {:.3f}) |\n",
                        e.value("rms_error_mm", 0.0), e.value("p95_error_mm", 0.0),
                        e.value("max_error_mm", 0.0));
  report += fmt::format("| reconstructed | {:.3f}% of marker samples seen by 2+ cameras |\n",
                        e.value("reconstructed_percent", 0.0));
  report += fmt::format("| labelling | {:.3f}% correct, {} ghost markers |\n",
                        e.value("labelled_correct_percent", 0.0), e.value("ghosts", 0));
  for (const auto& a : e["joint_angles"]) {
    if (a.value("segment", std::string()) == "all") {
      report +=
          fmt::format("| skeleton | joint angle RMS {:.2f} deg (max {:.2f}) over all joints |\n",
                      a.value("rms_deg", 0.0), a.value("max_deg", 0.0));
    }
  }
  report += fmt::format(
      "| recognition (solved HTR, `{}` method) | {:.1f}% of exercise frames labelled right |\n",
      kRecognitionMethod, 100.0 * analysis::FrameAccuracy(solved, *labels, frames));
  report += fmt::format("| recognition (true motion) | {:.1f}% |\n\n",
                        100.0 * analysis::FrameAccuracy(truth, *labels, frames));
  report += "| exercise | solved % | true motion % |\n|---|---|---|\n";
  for (const auto& [name, fraction] : solved_by_label) {
    report += fmt::format("| {} | {:.1f} | {:.1f} |\n", name, 100.0 * fraction,
                          100.0 * truth_by_label.at(name));
  }
  report += "\nStage times:\n\n";
  double total = 0.0;
  for (const auto& [what, seconds] : timings_) {
    report += fmt::format("- {}: {:.1f} s\n", what, seconds);
    total += seconds;
  }
  report += fmt::format("- total: {:.1f} s\n", total);
  if (Status s = WriteFileAtomically(root_ / "report.md", report); !s.ok()) return fail(s);
  std::cout << "\n" << report << "\nreport: " << (root_ / "report.md").string() << "\n";
  return 0;
}

}  // namespace

void AddDemoCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<DemoArgs>();
  CLI::App* cmd = app.add_subcommand(
      "demo",
      "the whole session on the simulator: wand and L-frame calibration, the calisthenics routine "
      "captured through the pipeline, reconstruction, HTR, recognition, and a report");
  cmd->add_option("--out", args->out, "output folder (must not exist or be empty)")
      ->capture_default_str();
  cmd->add_option("--seconds", args->performer_s,
                  "seconds of the routine to capture (0 = all, about 58)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  cmd->add_option("--wand-seconds", args->wand_s, "seconds of wand wave")
      ->capture_default_str()
      ->check(CLI::Range(5.0, 600.0));
  cmd->add_option("--lframe-seconds", args->lframe_s, "seconds of L-frame")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 60.0));
  cmd->add_option("--seed", args->seed, "simulator seed")->capture_default_str();
  cmd->add_option("--sync", args->sync, "camera timing: hardware or free")
      ->capture_default_str()
      ->check(CLI::IsMember({"hardware", "free"}));
  cmd->callback([args, exit_code] {
    std::error_code ec;
    const fs::path self = fs::read_symlink("/proc/self/exe", ec);
    if (ec) {
      std::cerr << "mocap demo: error: cannot find the mocap executable (/proc/self/exe): "
                << ec.message() << "\n";
      *exit_code = 1;
      return;
    }
    Demo demo(*args, self.string());
    *exit_code = demo.Run();
  });
}

}  // namespace mocap::apps
