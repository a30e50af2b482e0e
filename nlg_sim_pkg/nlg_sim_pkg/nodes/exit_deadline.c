/* A deadline for a node's teardown that needs no Python: a detached thread that sleeps, writes a
 * line to stderr and ends the process with _exit(code) (nodes/exit_deadline.py says why).
 *
 * The teardown of rclpy and Fast DDS (destroying the entities, the executor, the participant)
 * runs in C++ and can block there while holding the GIL; a Python timer thread then never runs,
 * so only a thread that does not need the interpreter can still end the process.
 */
#include <Python.h>
#include <errno.h>
#include <pthread.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static struct {
  struct timespec wait;
  int code;
  char line[512];
} deadline;
static pthread_once_t armed = PTHREAD_ONCE_INIT;
static int started = -1; /* 0 once the thread runs, else the pthread error */

static void *wait_then_exit(void *unused) {
  (void)unused;
  struct timespec left = deadline.wait;
  while (nanosleep(&left, &left) != 0 && errno == EINTR) {
  }
  size_t length = strlen(deadline.line);
  if (length > 0 && write(STDERR_FILENO, deadline.line, length) < 0) { /* nothing left to tell it to */
  }
  _exit(deadline.code);
  return NULL;
}

static void start(void) {
  pthread_attr_t attributes;
  pthread_t thread;
  pthread_attr_init(&attributes);
  pthread_attr_setdetachstate(&attributes, PTHREAD_CREATE_DETACHED);
  started = pthread_create(&thread, &attributes, wait_then_exit, NULL);
  pthread_attr_destroy(&attributes);
}

/* End the process with `code` after `seconds`, writing `line` to stderr first. Once a process (a
 * second call changes nothing). Returns 0, or the error of pthread_create. */
int exit_deadline_arm(double seconds, int code, const char *line) {
  if (started == -1) {
    if (seconds < 0.0) seconds = 0.0;
    deadline.wait.tv_sec = (time_t)seconds;
    deadline.wait.tv_nsec = (long)((seconds - (double)deadline.wait.tv_sec) * 1e9);
    deadline.code = code;
    strncpy(deadline.line, line ? line : "", sizeof deadline.line - 1);
  }
  pthread_once(&armed, start);
  return started;
}

/* A real (empty) extension module, so the import system finds the library wherever the package is
 * installed; exit_deadline.py loads it with ctypes (as core/compiled_library.py does the kernels). */
static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_exit_deadline", "teardown deadline of a node", -1,
                                    NULL, NULL, NULL, NULL, NULL};
PyMODINIT_FUNC PyInit__exit_deadline(void) { return PyModule_Create(&module); }
