#pragma once

#include <sys/types.h>

#include <atomic>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace nbvgrasp::experiment {

/// Runs tasks 0..count-1 in `workers` forked processes, one task at a time each, handed out in
/// order as workers become free; every result is delivered to the calling process.
///
/// Why processes: ODE serialises collision detection and stepping across the threads of a process
/// (shared collision caches and random generator), so worker threads gave about 1.1 cores.
///
/// - `run(i)` runs in a worker and returns the task's result text; it must not throw.
/// - `next()` (in the caller) returns the next task index to hand out, or nullopt to stop handing
///   out (the tasks in flight still finish).
/// - `deliver(i, result)` (in the caller) receives each result as it arrives.
/// - `died(i, why)` (in the caller): the worker running task i ended without a result (a crash or a
///   kill); the pool goes on with the other workers.
///
/// Workers ignore SIGINT and SIGTERM (the caller decides when to stop) and die with the caller
/// (PR_SET_PDEATHSIG). Fork is called from the calling thread: the caller must not hold locks
/// other threads need, and workers limit TBB to one thread. Throws InputError when a worker cannot
/// be started.
void run_in_worker_processes(int workers, const std::function<std::string(std::size_t)>& run,
                             const std::function<std::optional<std::size_t>()>& next,
                             const std::function<void(std::size_t, const std::string&)>& deliver,
                             const std::function<void(std::size_t, const std::string&)>& died);

}  // namespace nbvgrasp::experiment
