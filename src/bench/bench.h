#pragma once
/// The benchmark (include/clrt/bench.h) as JSON objects, for clrt's own code: `clrt bench`
/// prints and writes these without parsing the public functions' text back, and the public
/// functions are these dumped.
#include <clrt/bench.h>

#include <nlohmann/json.hpp>

#include <string>

namespace clrt {

/// bench_scene's report.
nlohmann::json bench_scene_json(const std::string& scene_path, const BenchOptions& options);
/// bench_quality's report.
nlohmann::json bench_quality_json(const std::string& scene_path, const BenchOptions& options);
/// bench_scaling's report.
nlohmann::json bench_scaling_json(const BenchOptions& options);
/// bench_convergence's report.
nlohmann::json bench_convergence_json(const BenchOptions& options, Device& device);

}  // namespace clrt
