// The firmware's controller (../parolab/controller.cpp, unchanged) on the host, with a
// simulated first-order actuator per joint, speaking protocol v2 on a pseudo-terminal:
//
//   g++ -O2 -I<dir with robot_config.h> -I../parolab sim.cpp ../parolab/*.cpp -o parolab-sim
//   ./parolab-sim [--link PATH] [--tau SECONDS]
//
// Prints "PTY <path>" first, then "EVENT WATCHDOG <ms>ms" / "EVENT STOPPED <fault>" lines,
// like the Python emulator, so the same tests run against both. On stdin, "quit" ends it and
// "jolt I Q" moves joint I to Q (as after a slipping coupling: the RANGE stop's test input).
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "controller.h"
#include "robot_config.h"

using parolab::Controller;
using parolab::Writer;

static volatile sig_atomic_t g_quit = 0;
static void onSignal(int) { g_quit = 1; }

static double nowS() {
  timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

// millis() of the simulated board for a time in seconds on the same clock as nowS()
static uint32_t msOf(double s) { return (uint32_t)(uint64_t)(s * 1000.0); }

int main(int argc, char** argv) {
  const char* link = nullptr;
  double tau = 0.02;
  for (int i = 1; i < argc; ++i) {
    if (!strcmp(argv[i], "--link") && i + 1 < argc) link = argv[++i];
    else if (!strcmp(argv[i], "--tau") && i + 1 < argc) tau = atof(argv[++i]);
    else {
      fprintf(stderr, "usage: %s [--link PATH] [--tau SECONDS]\n", argv[0]);
      return 2;
    }
  }
  int master = posix_openpt(O_RDWR | O_NOCTTY);
  if (master < 0 || grantpt(master) || unlockpt(master)) return perror("pty"), 1;
  const char* path = ptsname(master);
  int slave = open(path, O_RDWR | O_NOCTTY);  // held open so the host may reopen it
  termios tio;
  tcgetattr(slave, &tio);
  cfmakeraw(&tio);
  tcsetattr(slave, TCSANOW, &tio);
  if (link) {
    unlink(link);
    if (symlink(path, link)) return perror("symlink"), 1;
  }
  // SIGTERM/SIGINT end the loop so the --link symlink is removed (a host still retrying it
  // must not reach whichever process reuses the pty number)
  signal(SIGTERM, onSignal);
  signal(SIGINT, onSignal);
  printf("PTY %s\n", path);
  fflush(stdout);

  const uint8_t n = PAROLAB_JOINTS;
  Controller ctl(PAROLAB_ROBOT, kJoints, n, kGainBounds);
  float q[n], v[n], duty[n];
  for (uint8_t i = 0; i < n; ++i) {
    q[i] = kHome[i];
    v[i] = 0;
    ctl.setMeasured(i, q[i]);
  }
  char line[parolab::kMaxLine + 1];
  size_t len = 0;
  bool too_long = false;
  char reply[parolab::kMaxLine + 8];
  double last = nowS();
  const double tick = 0.002;
  bool was_armed = false;
  pollfd fds[2] = {{master, POLLIN, 0}, {0, POLLIN, 0}};
  while (!g_quit) {
    if (poll(fds, 2, 1) < 0) continue;  // EINTR: g_quit decides
    // control ticks first: input that arrived while this process was not scheduled must not
    // feed a watchdog that should already have fired. Each tick is stamped with its own
    // simulated time (every 2 ms), not the time it happened to run at, so the watchdog stops
    // on the first tick more than 300 ms after the last frame however late the catch-up runs.
    double t = nowS();
    while (t - last >= tick) {
      last += tick;
      ctl.tick(msOf(last), (float)tick, q, duty);
      for (uint8_t i = 0; i < n; ++i) {
        double u = ctl.armed() ? duty[i] * 1.5 * kJoints[i].vmax : 0.0;
        v[i] += (u - v[i]) * (1 - exp(-tick / tau));
        if (!ctl.armed()) v[i] = 0;
        q[i] += v[i] * tick;
      }
      if (was_armed && !ctl.armed()) {
        if (ctl.fault() == parolab::FAULT_WATCHDOG)
          printf("EVENT WATCHDOG %u.0ms\n", (unsigned)ctl.lastWatchdogLatency());
        printf("EVENT STOPPED %s\n", ctl.faultName());
        fflush(stdout);
      }
      was_armed = ctl.armed();
    }
    if (fds[1].revents) {
      char cmd[64];
      ssize_t k = read(0, cmd, sizeof cmd - 1);
      if (k <= 0) fds[1].fd = -1;  // stdin closed: keep serving, as the Python emulator
      else if (!strncmp(cmd, "quit", 4)) break;
      else if (!strncmp(cmd, "jolt ", 5)) {  // "jolt I Q": joint I's position jumps to Q
        cmd[k] = 0;
        char* end = nullptr;
        long i = strtol(cmd + 5, &end, 10);
        if (end != cmd + 5 && i >= 0 && i < n) {
          q[i] = (float)atof(end);
          v[i] = 0;
        }
      }
    }
    if (fds[0].revents & POLLIN) {
      char buf[512];
      ssize_t k = read(master, buf, sizeof buf);
      for (ssize_t j = 0; j < k; ++j) {
        char c = buf[j];
        if (c == '\n') {
          Writer out(reply, sizeof reply);
          if (too_long) {
            Controller::tooLong(out);
          } else {
            line[len] = 0;
            ctl.handle(line, msOf(nowS()), out);
          }
          size_t m = out.finish();
          if (m && write(master, out.data(), m) < 0) return 1;
          len = 0;
          too_long = false;
        } else if (len < parolab::kMaxLine - 1) {
          line[len++] = c;
        } else {
          too_long = true;
        }
      }
    }
  }
  if (link) unlink(link);
  return 0;
}
