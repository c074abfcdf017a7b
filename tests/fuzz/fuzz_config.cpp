// libFuzzer target: YAML configuration files (load_config, data/configs/*.yaml).

#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nbvgrasp;
  const std::string path = fuzz::write_input("config.yaml", data, size);
  Config config;
  bool accepted = false;
  try {
    config = load_config(path);
    accepted = true;
  } catch (const Error&) {
  }
  if (accepted) {
    // Outside the try: to_yaml is exact (17 digits, quoted strings), so an accepted file must give
    // the same configuration back; a ConfigError here is a finding, not a rejection.
    config.validate();
    const std::string text = to_yaml(config);
    fuzz::require(to_yaml(parse_config(text, "round trip")) == text,
                  "to_yaml/parse_config round trip");
  }
  // The same bytes as a --set value of one key.
  try {
    Config config;
    apply_override(&config,
                   "planner.alpha=" + std::string(reinterpret_cast<const char*>(data), size));
    config.validate();
  } catch (const Error&) {
  }
  return 0;
}
