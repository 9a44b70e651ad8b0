#pragma once
// A child program with its stdout on a pipe: started with posix_spawn, its lines read with a
// timeout, stopped with a signal, its exit status collected. For the bench, which runs the
// controller, the plant and the bus hub as separate processes.
#include <string>
#include <vector>

namespace exc::bench {

class ChildProcess {
 public:
  ChildProcess(const std::string& program, const std::vector<std::string>& args);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // Reads stdout until a line containing `marker` (true) or the timeout/EOF (false); every
  // line read is kept in output().
  bool wait_for_line(const std::string& marker, double timeout_s);
  // Waits for the exit (reading the rest of stdout); false on timeout. exit_code() after.
  bool wait_exit(double timeout_s);
  void signal(int sig);
  int exit_code() const { return exit_code_; }  // -signal if killed by one
  bool running() const { return running_; }
  const std::string& output() const { return output_; }
  const std::string& name() const { return name_; }

 private:
  void drain(double timeout_s);
  std::string name_;
  int pid_ = -1, fd_ = -1;
  bool running_ = false;
  int exit_code_ = -1;
  std::string output_, partial_;
};

}  // namespace exc::bench
