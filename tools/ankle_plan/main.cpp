// ankle-plan: kinematics and training planning from the command line (JSON on stdout).
// Exit codes: 0 answered (an unreachable pose is an answer), 2 bad input.
#include <CLI/CLI.hpp>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "ankle/config/geometry_toml.hpp"
#include "ankle/core/kinematics.hpp"
#include "ankle/core/limits.hpp"
#include "ankle/core/units.hpp"
#include "ankle/json/core_json.hpp"
#include "args.hpp"

namespace {

using namespace ankle;

constexpr int kExitOk = 0;
constexpr int kExitUsage = 2;

core::Geometry load_geometry(const std::string& path) {
  if (path.empty()) return core::Geometry::paper_default();
  return config::load_geometry_file(path);
}

void print(const nlohmann::json& doc) {
  std::cout << doc.dump() << '\n';
}

int run_ik(const std::string& pose_text, const std::string& geometry_path) {
  const core::Pose pose = tools::parse_triple(pose_text, "--pose-deg") * core::deg_to_rad(1.0);
  const core::Kinematics kinematics(load_geometry(geometry_path));
  const core::IkSolution ik = kinematics.inverse(pose);
  const core::Violations violations = core::check_pose(
      kinematics.geometry().rom, kinematics.geometry().stroke, pose, ik.displacement_m);
  print(json::ik_result(pose, ik, violations));
  return kExitOk;
}

int run_fk(const std::string& displacement_text, const std::string& geometry_path) {
  const core::Vec3 d = tools::parse_triple(displacement_text, "--displacement-mm") * 1e-3;
  const core::Kinematics kinematics(load_geometry(geometry_path));
  const core::FkResult fk = kinematics.forward(d);
  if (!fk.ok()) {
    throw tools::UsageError("--displacement-mm: no pose reaches these displacements (" +
                            std::string(core::to_string(fk.status)) + " after " +
                            std::to_string(fk.iterations) + " iterations)");
  }
  print(json::fk_result(fk));
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ankle-plan: kinematics and training planning for the 3-UPRU/S ankle robot"};
  app.require_subcommand(1);
  std::string geometry_path;

  std::string pose_text;
  CLI::App* ik = app.add_subcommand("ik", "inverse kinematics of one pose");
  ik->add_option("--pose-deg", pose_text,
                 "A,B,G: plantar(+)/dorsiflexion(-), inversion(+)/eversion(-), "
                 "adduction(+)/abduction(-) in degrees")
      ->required();
  ik->add_option("--geometry", geometry_path, "geometry TOML file (default: the paper's)");

  std::string displacement_text;
  CLI::App* fk = app.add_subcommand("fk", "forward kinematics of actuator displacements");
  fk->add_option("--displacement-mm", displacement_text, "D1,D2,D3 from home in mm")->required();
  fk->add_option("--geometry", geometry_path, "geometry TOML file (default: the paper's)");

  if (argc > 1 && argv[1][0] != '-') {
    const std::string command = argv[1];
    bool known = false;
    for (const CLI::App* sub : app.get_subcommands({}))
      known = known || sub->get_name() == command;
    if (!known) {
      std::cerr << "ankle-plan: error: unknown command '" << command << "' (try --help)\n";
      return kExitUsage;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "ankle-plan: error: " << e.what() << '\n';
    return kExitUsage;
  }

  try {
    if (ik->parsed()) return run_ik(pose_text, geometry_path);
    if (fk->parsed()) return run_fk(displacement_text, geometry_path);
  } catch (const std::exception& e) {
    // Bad numbers, bad geometry files and unreachable FK inputs: one line, exit 2.
    std::cerr << "ankle-plan: error: " << e.what() << '\n';
    return kExitUsage;
  }
  return kExitUsage;
}
