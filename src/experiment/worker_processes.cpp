#include "worker_processes.hpp"

#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <memory>

#include <tbb/global_control.h>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::experiment {

namespace {

constexpr std::uint64_t kStop = ~std::uint64_t{0};

// Whole-buffer I/O on a stream socket; false on EOF or error (the other side is gone).
bool send_all(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t k = ::send(fd, p, n, MSG_NOSIGNAL);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    p += k;
    n -= static_cast<std::size_t>(k);
  }
  return true;
}

bool recv_all(int fd, void* data, std::size_t n) {
  char* p = static_cast<char*>(data);
  while (n > 0) {
    const ssize_t k = ::recv(fd, p, n, 0);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    p += k;
    n -= static_cast<std::size_t>(k);
  }
  return true;
}

[[noreturn]] void worker_main(int fd, pid_t parent,
                              const std::function<std::string(std::size_t)>& run) {
  ::signal(SIGINT, SIG_IGN);
  ::signal(SIGTERM, SIG_IGN);
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(0);  // the caller died before prctl took effect
  // The workers already use every core: no nested parallelism (and no TBB worker threads, whose
  // state a fork does not carry over).
  const tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
  while (true) {
    std::uint64_t task = 0;
    if (!recv_all(fd, &task, sizeof task) || task == kStop) ::_exit(0);
    const std::string result = run(static_cast<std::size_t>(task));
    const std::uint64_t size = result.size();
    if (!send_all(fd, &size, sizeof size) || !send_all(fd, result.data(), result.size()))
      ::_exit(0);
  }
}

// Waits for a worker that has ended (or is about to) and returns its wait status.
int reap(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return status;
}

struct Worker {
  pid_t pid = -1;
  int fd = -1;
  std::optional<std::size_t> task;  // in flight
};

std::string exit_text(int status) {
  if (WIFSIGNALED(status))
    return std::string("worker process killed by signal ") + std::to_string(WTERMSIG(status)) +
           " (" + ::strsignal(WTERMSIG(status)) + ")";
  if (WIFEXITED(status))
    return "worker process exited with status " + std::to_string(WEXITSTATUS(status)) +
           " without a result";
  return "worker process ended without a result";
}

}  // namespace

void run_in_worker_processes(int workers, const std::function<std::string(std::size_t)>& run,
                             const std::function<std::optional<std::size_t>()>& next,
                             const std::function<void(std::size_t, const std::string&)>& deliver,
                             const std::function<void(std::size_t, const std::string&)>& died) {
  std::vector<Worker> pool;
  const pid_t self = ::getpid();
  auto finish = [&pool]() {
    for (Worker& w : pool) {
      if (w.fd >= 0) ::close(w.fd);
      w.fd = -1;
      if (w.pid > 0) reap(w.pid);
      w.pid = -1;
    }
  };
  // A worker whose channel broke: it is gone; its task in flight is reported as lost.
  auto lost = [&died](Worker& w) {
    const int status = reap(w.pid);
    w.pid = -1;
    ::close(w.fd);
    w.fd = -1;
    const std::size_t task = *w.task;
    w.task.reset();
    died(task, exit_text(status));
  };
  for (int i = 0; i < workers; ++i) {
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) {
      finish();
      throw InputError(std::string("--jobs: cannot create a worker channel: ") +
                       std::strerror(errno));
    }
    const pid_t pid = ::fork();
    if (pid < 0) {
      ::close(sv[0]);
      ::close(sv[1]);
      finish();
      throw InputError(std::string("--jobs: cannot start a worker process: ") +
                       std::strerror(errno));
    }
    if (pid == 0) {
      ::close(sv[0]);
      for (const Worker& w : pool) ::close(w.fd);  // the earlier workers' channels
      worker_main(sv[1], self, run);
    }
    ::close(sv[1]);
    Worker w;
    w.pid = pid;
    w.fd = sv[0];
    pool.push_back(w);
  }
  // Hand out one task per worker, then one more each time a result comes back.
  auto hand_out = [&](Worker& w) {
    w.task = next();
    const std::uint64_t msg = w.task ? static_cast<std::uint64_t>(*w.task) : kStop;
    // A worker gone before it got its task: that task is lost with it.
    if (!send_all(w.fd, &msg, sizeof msg) && w.task) lost(w);
  };
  for (Worker& w : pool) hand_out(w);
  while (true) {
    std::vector<pollfd> fds;
    std::vector<Worker*> owners;
    for (Worker& w : pool)
      if (w.task) {
        fds.push_back({w.fd, POLLIN, 0});
        owners.push_back(&w);
      }
    if (fds.empty()) break;
    if (::poll(fds.data(), fds.size(), -1) < 0) {
      if (errno == EINTR) continue;
      finish();
      throw InputError(std::string("--jobs: waiting for the workers failed: ") +
                       std::strerror(errno));
    }
    for (std::size_t k = 0; k < fds.size(); ++k) {
      if (!(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      Worker& w = *owners[k];
      const std::size_t task = *w.task;
      std::uint64_t size = 0;
      std::string result;
      bool ok = recv_all(w.fd, &size, sizeof size);
      if (ok) {
        result.resize(size);
        ok = recv_all(w.fd, result.data(), size);
      }
      if (!ok) {
        lost(w);
        continue;
      }
      deliver(task, result);
      hand_out(w);
    }
  }
  finish();
}

}  // namespace nbvgrasp::experiment
