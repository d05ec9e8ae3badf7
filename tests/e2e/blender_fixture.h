// What the tests of the .blend export share: Blender on the PATH, and the built-in engine's
// RMSE against Cycles from a `dispatcher compare ... --engines blender,builtin` run.
#pragma once

#include "adapters/process/process.h"
#include "harness.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <string>

namespace e2e {

struct BlenderTest : DispatcherTest {
  void SetUp() override {
    DispatcherTest::SetUp();
    if (dispatcher::find_on_path("blender").empty())
      FAIL() << "blender is not installed (scripts/setup installs it)";
  }
  // The builtin row of the compare.json at `path` (a failure and null when there is none).
  static nlohmann::json builtin_row(const fs::path& path) {
    nlohmann::json doc = nlohmann::json::parse(slurp(path));
    for (auto& row : doc["rows"])
      if (row["engine"] == "builtin") return row;
    ADD_FAILURE() << "no builtin row: " << doc.dump(1);
    return nullptr;
  }
  // That row's RMSE against Cycles (the common reference) in 1/255, printed with `what`;
  // 255 and a failure when the built-in run failed.
  static double rmse_from_cycles(const fs::path& path, const std::string& what) {
    const nlohmann::json row = builtin_row(path);
    if (row.is_null() || !row["ok"]) {
      ADD_FAILURE() << "the built-in run failed: " << row.dump();
      return 255;
    }
    const double rmse = row["common"]["rmse"].get<double>() * 255;
    std::printf("built-in against Cycles, %s: RMSE %.2f/255\n", what.c_str(), rmse);
    return rmse;
  }
};

}  // namespace e2e
