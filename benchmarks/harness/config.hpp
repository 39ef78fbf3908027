// Run configuration: harness defaults, then the method's defaults, then the preset, then
// --set overrides. Every layer may only change keys that exist, with values of their type.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "agents/learner.hpp"

namespace sb::bench {

// The harness's own sections: "run" (the loop schedule) and "sim" (environment settings).
nlohmann::json harness_defaults();

// A method's config before any preset or --set: the harness defaults with the method's own.
nlohmann::json default_config(const agents::MethodInfo& method);

// What an older run directory ran with for keys its config.json does not store (they were added
// to the code after it was made): each new key's default reproduced the old behaviour, except
// the keys whose default later changed on evidence (MethodInfo::paper_literal), which ran at
// their earlier value, the paper's. Used where a stored run is loaded or resumed.
nlohmann::json older_run_defaults(const agents::MethodInfo& method);

// Overlays `over` onto `base`; throws UsageError naming the key path ("agent.eps0") of an
// unknown key or a value of the wrong type.
void overlay(nlohmann::json& base, const nlohmann::json& over, const std::string& path = "");

// "agent.eps0=0.3", "agent.ensemble=[5,3]", "sim.lookat=com": the value is read as JSON when
// it parses, else as a string. Throws UsageError for a malformed line.
nlohmann::json parse_set(const std::string& assignment);

// A preset by name (benchmarks/presets/NAME.json) or by path to a .json file.
// The source tree the binary was built from (presets, results/, data/ live there).
std::filesystem::path source_dir();

nlohmann::json load_preset(const std::string& name_or_path);
std::filesystem::path preset_dir();
std::vector<std::string> preset_names();

// The full resolved config of one run: {"method", "env", "view", "seed", "preset", "run",
// "sim", "agent"}.
nlohmann::json resolve_config(const agents::MethodInfo& method, const std::string& env, const std::string& view,
                              std::uint64_t seed, const std::string& preset, const std::vector<std::string>& sets);

// Reads a JSON file; throws UsageError naming the file on I/O or parse errors.
nlohmann::json read_json_file(const std::filesystem::path& file);
// Writes `j` (indented) through write_file_atomic.
void write_json_file(const std::filesystem::path& file, const nlohmann::json& j);
// Writes `text` through a temporary file and a rename (creating the parent directories);
// throws UsageError when it cannot.
void write_file_atomic(const std::filesystem::path& file, const std::string& text);

}  // namespace sb::bench
