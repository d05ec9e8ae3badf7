#include "dispatcher/core/oiio_module.h"

#include "dispatcher/core/errors.h"

#include <dlfcn.h>

#include <filesystem>
#include <future>
#include <mutex>
#include <string>
#include <vector>

namespace dispatcher {
namespace fs = std::filesystem;

namespace {

std::mutex loading_mutex;
std::shared_future<void*> loading;

void* open_module() {
  std::error_code ec;
  const fs::path here = fs::read_symlink("/proc/self/exe", ec).parent_path();
  const std::vector<fs::path> places{here / "dispatcher_oiio.so",
                                     here / "../lib/dispatcher/dispatcher_oiio.so",
                                     DISPATCHER_OIIO_MODULE_INSTALLED};
  std::string looked;
  for (const fs::path& p : places) {
    if (!fs::is_regular_file(p, ec)) {
      looked += (looked.empty() ? "" : ", ") + p.lexically_normal().string();
      continue;
    }
    if (void* handle = dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL)) return handle;
    throw Error(p.string() + ": cannot load the OpenImageIO module: " + dlerror());
  }
  throw Error("the OpenImageIO module dispatcher_oiio.so is not installed (looked at " + looked +
              ")");
}

std::shared_future<void*> module() {
  std::lock_guard<std::mutex> lock(loading_mutex);
  if (!loading.valid()) loading = std::async(std::launch::async, open_module).share();
  return loading;
}

}  // namespace

void preload_oiio_module() { module(); }

void* oiio_module_entry(const char* name) {
  if (void* linked = dlsym(RTLD_DEFAULT, name)) return linked;
  void* handle = module().get();
  if (void* entry = dlsym(handle, name)) return entry;
  throw Error(std::string("the OpenImageIO module has no entry point ") + name + ": " + dlerror());
}

}  // namespace dispatcher
