// glint: the offline command line. It only dispatches; the work is in libraries.
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "core/util/error.h"
#include "server/cli/commands.h"

namespace {

const char* kUsage = R"(usage: glint COMMAND [options]

  simulate SCENE.json --out DIR
      render a synthetic capture: photos/, lights.lp, lights.json, camera.json,
      mesh.ply, truth.ply, scene_truth.json
  fit --mesh M --camera C.json --lights L.lp|L.json --out R.ply [--json R.json]
      [--method seed|robust] [--cycles N] [--encoding auto|linear|srgb]
      [--loss cauchy|huber|none] [--loss-scale S] [--incremental] [--backend cpu|cpu-simd|gl|auto]
      [--skip-bad-photos] [--no-shadows]
  relight --fit R.ply --camera C.json --light x,y,z --out IMG.png
      [--intensity I] [--no-shadows] [--linear16]
  compare --truth T.ply --fit R.ply
  suggest --mesh M --camera C.json --lights L.lp [--k 3] [--planner uncertainty|seed-bins]
      [--min-elevation DEG] [--max-elevation DEG] [--block "az,el,half;..."] [--reachable DOME.lp]
      [--coverage-map PNG] [--uncertainty-map PNG] [--view CAMERA.json]
      fit incrementally, print the coverage summary and the next lights (azimuth/elevation)
  plan-eval [--scenes sphere,bunny,concave] [--strategies seed-bins,uncertainty,spiral,random]
      [--max-photos 64] [--out DIR] [rig limits as for suggest]
      simulated capture loops: photos to 95% well_determined, errors at 16/32/64, plot
  bench [--vertices 10000,100000,1000000] [--photos 16,64,256] [--backends cpu,cpu-simd,gl] [--cycles 4]
      fit throughput per optimisation cycle, CPU and GL, beside the memory bandwidth
  bench-latency [--resolution 500] [--photos 64] [--image 640] [--planner both|bins|uncertainty]
      [--backend cpu|cpu-simd|gl|auto] [--candidates 160]
      photo-to-suggestion latency on a relief of resolution^2 vertices (500: 250k)
  bench-ceres [--vertices 2000] [--photos 64]
      the same per-vertex problem in Ceres: time and final cost against Glint's minimiser
  bench-accuracy [--photos 8,16,32,64] [--cycles 1,2,4,8,40] [--out DIR]
      error of each parameter and relighting error on held-out lights against fit time
  demo [--out DIR]
      simulate the built-in demo scene, fit it with both methods, print the tables
)";

}  // namespace

int main(int argc, char** argv) {
  using Command = int (*)(const std::vector<std::string>&, std::ostream&, std::ostream&);
  const std::map<std::string, Command> commands = {
      {"simulate", &glint::cli::RunSimulate}, {"fit", &glint::cli::RunFit},
      {"relight", &glint::cli::RunRelight},   {"compare", &glint::cli::RunCompare},
      {"suggest", &glint::cli::RunSuggest},   {"plan-eval", &glint::cli::RunPlanEval},
      {"bench", &glint::cli::RunBench},       {"bench-latency", &glint::cli::RunBenchLatency},
      {"bench-ceres", &glint::cli::RunBenchCeres},   {"bench-accuracy", &glint::cli::RunBenchAccuracy},
      {"demo", &glint::cli::RunDemo}};
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::cout << kUsage;
    return argc < 2 ? 2 : 0;
  }
  const std::string name = argv[1];
  auto it = commands.find(name);
  if (it == commands.end()) {
    std::cerr << "glint: unknown command '" << name << "'\n" << kUsage;
    return 2;
  }
  std::vector<std::string> args(argv + 2, argv + argc);
  try {
    return it->second(args, std::cout, std::cerr);
  } catch (const glint::InputError& e) {
    std::cerr << "glint " << name << ": error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "glint " << name << ": internal error: " << e.what() << "\n";
    return 1;
  }
}
