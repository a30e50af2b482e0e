/* A deadline for a node's teardown that needs no Python: a detached thread that watches the
 * teardown and, once it has stopped making progress, writes a line to stderr, has every thread's
 * stack written (SIGUSR1, faulthandler's handler, when one is installed) and ends the process with
 * _exit(code) (nodes/exit_deadline.py says why).
 *
 * The teardown of rclpy and Fast DDS (destroying the entities, the executor, the participant)
 * runs in C++ and can block there while holding the GIL; a Python timer thread then never runs,
 * so only a thread that does not need the interpreter can still end the process. Blocked means no
 * progress: after `grace` seconds the process is ended once it used less than IDLE_CPU seconds of
 * CPU over the last WINDOW seconds (a teardown that is only slow, on a loaded machine, still gets
 * CPU and is let finish), and after `limit` seconds in any case.
 *
 * Before the end it removes the process's own Fast DDS shared-memory segment (/dev/shm/fastrtps_<16
 * hex digits>, the one whose lock file "_el" it holds open), as the participant's destructor would
 * have: a teardown cut short left it behind (a lifecycle test of a clean-clone CI run: one of eleven
 * nodes blocked in destroy_node on a quiet machine). Peers that mapped it keep their mapping; the
 * port segments (fastrtps_portNNNN) are shared by the domain and stay. Plain system calls only
 * (getdents64, readlink, unlink): the blocked main thread may hold any lock, malloc's included.
 */
#include <Python.h>
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <string.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#define POLL 0.05      /* s between looks */
#define WINDOW 1.0     /* s over which the CPU used is measured */
#define IDLE_CPU 0.02  /* s of CPU in WINDOW below which the teardown makes no progress */
#define SAMPLES 64     /* ring of CPU readings: > WINDOW / POLL */
#define STACKS_WAIT 0.3 /* s for the stacks to be written before the end */

static struct {
  double grace, limit;
  int code;
  char line[512];
} deadline;
static pthread_once_t armed = PTHREAD_ONCE_INIT;
static int started = -1; /* 0 once the thread runs, else the pthread error */

static double seconds_of(clockid_t clock) {
  struct timespec t;
  clock_gettime(clock, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void pause_for(double seconds) {
  struct timespec left = {(time_t)seconds, (long)((seconds - (double)(time_t)seconds) * 1e9)};
  while (nanosleep(&left, &left) != 0 && errno == EINTR) {
  }
}

/* "/dev/shm/fastrtps_" followed by 16 hex digits and "_el": a participant's lock file */
static int is_own_lock(const char *target, size_t length) {
  static const char prefix[] = "/dev/shm/fastrtps_";
  const size_t n = sizeof prefix - 1;
  if (length != n + 16 + 3 || strncmp(target, prefix, n) != 0 || strcmp(target + n + 16, "_el") != 0) return 0;
  for (size_t i = n; i < n + 16; ++i) {
    const char c = target[i];
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return 0;
  }
  return 1;
}

struct linux_dirent64 {
  unsigned long long d_ino;
  long long d_off;
  unsigned short d_reclen;
  unsigned char d_type;
  char d_name[];
};

static void remove_own_segments(void) {
  const int dir = open("/proc/self/fd", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir < 0) return;
  char entries[4096], link[64], target[256];
  for (;;) {
    const long got = syscall(SYS_getdents64, dir, entries, sizeof entries);
    if (got <= 0) break;
    for (long at = 0; at < got;) {
      const struct linux_dirent64 *entry = (const struct linux_dirent64 *)(entries + at);
      at += entry->d_reclen;
      if (entry->d_name[0] < '0' || entry->d_name[0] > '9') continue;
      const size_t name_length = strlen(entry->d_name);
      if (name_length > sizeof link - sizeof "/proc/self/fd/") continue;
      memcpy(link, "/proc/self/fd/", sizeof "/proc/self/fd/" - 1);
      memcpy(link + sizeof "/proc/self/fd/" - 1, entry->d_name, name_length + 1);
      const ssize_t length = readlink(link, target, sizeof target - 1);
      if (length <= 0) continue;
      target[length] = '\0';
      if (!is_own_lock(target, (size_t)length)) continue;
      unlink(target);
      target[length - 3] = '\0'; /* the segment itself */
      unlink(target);
    }
  }
  close(dir);
}

static void *watch(void *unused) {
  (void)unused;
  const double start = seconds_of(CLOCK_MONOTONIC);
  double at[SAMPLES], cpu[SAMPLES];
  int count = 0;
  for (;;) {
    pause_for(POLL);
    const double now = seconds_of(CLOCK_MONOTONIC), used = seconds_of(CLOCK_PROCESS_CPUTIME_ID);
    at[count % SAMPLES] = now, cpu[count % SAMPLES] = used;
    ++count;
    if (now - start >= deadline.limit) break;
    if (now - start < deadline.grace) continue;
    /* the oldest reading at least WINDOW ago */
    int back = -1;
    for (int k = 1; k < count && k < SAMPLES; ++k) {
      const int i = (count - 1 - k) % SAMPLES;
      if (now - at[i] >= WINDOW) {
        back = i;
        break;
      }
    }
    if (back >= 0 && used - cpu[back] < IDLE_CPU) break;
  }
  size_t length = strlen(deadline.line);
  if (length > 0 && write(STDERR_FILENO, deadline.line, length) < 0) { /* nothing left to tell it to */
  }
  struct sigaction handler;
  if (sigaction(SIGUSR1, NULL, &handler) == 0 && handler.sa_handler != SIG_DFL && handler.sa_handler != SIG_IGN) {
    kill(getpid(), SIGUSR1); /* faulthandler's handler writes every thread's stack, without the GIL */
    pause_for(STACKS_WAIT);
  }
  remove_own_segments();
  _exit(deadline.code);
  return NULL;
}

static void start_watch(void) {
  pthread_attr_t attributes;
  pthread_t thread;
  pthread_attr_init(&attributes);
  pthread_attr_setdetachstate(&attributes, PTHREAD_CREATE_DETACHED);
  started = pthread_create(&thread, &attributes, watch, NULL);
  pthread_attr_destroy(&attributes);
}

/* End the process with `code` once the teardown makes no progress after `grace` s, or after `limit` s,
 * writing `line` to stderr first. Once a process (a second call changes nothing). Returns 0, or the
 * error of pthread_create. */
int exit_deadline_arm(double grace, double limit, int code, const char *line) {
  if (started == -1) {
    deadline.grace = grace > 0.0 ? grace : 0.0;
    deadline.limit = limit > deadline.grace ? limit : deadline.grace;
    deadline.code = code;
    strncpy(deadline.line, line ? line : "", sizeof deadline.line - 1);
  }
  pthread_once(&armed, start_watch);
  return started;
}

/* A real (empty) extension module, so the import system finds the library wherever the package is
 * installed; exit_deadline.py loads it with ctypes (as core/compiled_library.py does the kernels). */
static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_exit_deadline", "teardown deadline of a node", -1,
                                    NULL, NULL, NULL, NULL, NULL};
PyMODINIT_FUNC PyInit__exit_deadline(void) { return PyModule_Create(&module); }
