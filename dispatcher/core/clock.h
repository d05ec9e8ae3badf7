// Time as the master sees it: real under mpirun, virtual in the simulator.
#pragma once

namespace dispatcher {

class Clock {
public:
  virtual ~Clock() = default;
  virtual double now() const = 0;  // seconds, monotonic
};

double now_seconds();          // monotonic wall clock
double process_cpu_seconds();  // this process, all its threads
double thread_cpu_seconds();   // the calling thread

class SteadyClock final : public Clock {
public:
  double now() const override { return now_seconds(); }
};

}  // namespace dispatcher
