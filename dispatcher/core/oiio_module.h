// Everything built on OpenImageIO is a module of its own, dispatcher_oiio.so beside the binary:
// Debian's OpenImageIO pulls in 271 shared libraries, 0.3-0.45 s of CPU per process to load,
// which a rank would pay for nothing. Rank 0 loads it for a job or command that uses it (the
// live page, colour management, frames other than RGB PNG, compare and simulate:
// dispatcher/run/rank_zero.h); a worker only for an image that image_read.h leaves to it. A program
// that links the module's code in (the tests) finds the entry points in itself and loads nothing.
#pragma once

namespace dispatcher {

// The module's extern "C" entry point `name`, loaded on first use. Throws Error naming the file
// and the loader's message when the module cannot be found or loaded.
void* oiio_module_entry(const char* name);

// Starts loading the module on a thread of its own, so that the load overlaps what the caller
// does next; a failure shows at the first oiio_module_entry.
void preload_oiio_module();

}  // namespace dispatcher
