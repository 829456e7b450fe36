/* Run the compiled firmware (parolab.elf) in simavr as an ATmega2560 at 16 MHz, with UART0
 * on a pseudo-terminal (simavr's uart_pty part), paced to real time so that millis() and the
 * 300 ms watchdog mean wall-clock milliseconds.
 *
 *   cc -O2 run.c -o parolab-simavr -lsimavr -lsimavrparts -lelf -lpthread
 *   ./parolab-simavr parolab.elf [--adc MV,MV,...] [--link PATH]
 *
 * --adc gives the potentiometer voltages (millivolts, 5 V reference) of ADC0, ADC1, ...;
 * there is no actuator model here (the joints do not move): this checks the real AVR build's
 * protocol, limits and watchdog. Prints "PTY <path>" first, like the emulator; --link makes
 * PATH a symlink to the pty.
 */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <simavr/avr_adc.h>
#include <simavr/avr_ioport.h>
#include <simavr/parts/uart_pty.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>

static uart_pty_t uart_pty;
static const char* link_path = NULL;

static void on_signal(int sig) {
  (void)sig;
  if (link_path) unlink(link_path); /* async-signal-safe */
  _exit(0);
}

static double wall(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

int main(int argc, char** argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: %s parolab.elf [--adc MV,MV,...]\n", argv[0]);
    return 2;
  }
  uint32_t adc[16];
  int n_adc = 0;
  const char* link = NULL;
  for (int i = 2; i < argc; ++i) {
    if (!strcmp(argv[i], "--adc") && i + 1 < argc) {
      char* s = argv[++i];
      while (*s && n_adc < 16) {
        adc[n_adc++] = (uint32_t)strtoul(s, &s, 10);
        if (*s == ',') ++s;
      }
    } else if (!strcmp(argv[i], "--link") && i + 1 < argc) {
      link = argv[++i];
    } else {
      fprintf(stderr, "%s: unknown argument %s\n", argv[0], argv[i]);
      return 2;
    }
  }
  elf_firmware_t fw;
  memset(&fw, 0, sizeof fw);
  if (elf_read_firmware(argv[1], &fw) != 0) {
    fprintf(stderr, "cannot read %s\n", argv[1]);
    return 1;
  }
  strcpy(fw.mmcu, "atmega2560");
  fw.frequency = 16000000;
  avr_t* avr = avr_make_mcu_by_name(fw.mmcu);
  if (!avr) return 1;
  avr_init(avr);
  avr_load_firmware(avr, &fw);
  avr->vcc = avr->avcc = avr->aref = 5000;
  avr->log = 0;
  for (int i = 0; i < n_adc; ++i)
    avr_raise_irq(avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0 + i), adc[i]);
  uart_pty_init(avr, &uart_pty);
  uart_pty_connect(&uart_pty, '0');
  if (link) {
    unlink(link);
    if (symlink(uart_pty.port[0].slavename, link) != 0) {
      perror("symlink");
      return 1;
    }
  }
  link_path = link;
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  printf("PTY %s\n", uart_pty.port[0].slavename);
  fflush(stdout);

  double t0 = wall();
  uint64_t c0 = avr->cycle;
  for (;;) {
    int state = avr_run(avr);
    if (state == cpu_Done || state == cpu_Crashed) {
      fprintf(stderr, "AVR stopped (state %d)\n", state);
      return 1;
    }
    if (((avr->cycle - c0) & 0x3fff) < 64) {  /* about every millisecond of AVR time */
      double now = wall();
      double ahead = (double)(avr->cycle - c0) / avr->frequency - (now - t0);
      if (ahead > 0.002) {
        usleep((useconds_t)(ahead * 1e6));
      } else if (ahead < -0.010) { /* behind (busy host): never race to catch up, since */
        t0 = now;                  /* that would squeeze 300 ms of AVR time into less   */
        c0 = avr->cycle;           /* wall time; the AVR just runs slower than real time */
      }
    }
  }
}
