#include "protocol.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

namespace parolab {

uint8_t checksum(const char* s, size_t n) {
  uint8_t c = 0;
  for (size_t i = 0; i < n; ++i) {
    c ^= (uint8_t)s[i];
    for (uint8_t bit = 0; bit < 8; ++bit) {
      c = (c & 0x80) ? (uint8_t)((c << 1) ^ kCrc8Poly) : (uint8_t)(c << 1);
    }
  }
  return c;
}

static int hexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

const char* parse(char* line, Request& req) {
  size_t len = strlen(line);
  if (len > 0 && line[len - 1] == '\r') line[--len] = 0;
  char* star = strrchr(line, '*');
  if (!star || (size_t)(line + len - star) != 3) return "CSUM";
  int hi = hexDigit(star[1]), lo = hexDigit(star[2]);
  if (hi < 0 || lo < 0) return "CSUM";
  if (checksum(line, (size_t)(star - line)) != (uint8_t)(hi * 16 + lo)) return "CSUM";
  *star = 0;
  // split on single spaces; empty tokens are malformed
  const char* tokens[kMaxArgs + 2];
  uint8_t count = 0;
  char* p = line;
  while (true) {
    if (*p == 0 || *p == ' ') return "ARGS";
    if (count == kMaxArgs + 2) return "ARGS";
    tokens[count++] = p;
    char* space = strchr(p, ' ');
    if (!space) break;
    *space = 0;
    p = space + 1;
  }
  if (count < 2) return "ARGS";
  const char* seq = tokens[0];
  size_t sl = strlen(seq);
  if (sl > 3) return "ARGS";
  for (size_t i = 0; i < sl; ++i)
    if (seq[i] < '0' || seq[i] > '9') return "ARGS";
  if (atoi(seq) > 255) return "ARGS";
  req.seq = seq;
  req.verb = tokens[1];
  req.nargs = count - 2;
  for (uint8_t i = 0; i < req.nargs; ++i) req.args[i] = tokens[i + 2];
  return nullptr;
}

bool parseFloat(const char* text, float& out) {
  char* end = nullptr;
  double v = strtod(text, &end);
  if (end == text || *end != 0) return false;
  if (isnan(v) || isinf(v)) return false;
  out = (float)v;
  return true;
}

bool parseIndex(const char* text, uint8_t& out) {
  size_t n = strlen(text);
  if (n == 0 || n > 3) return false;
  for (size_t i = 0; i < n; ++i)
    if (text[i] < '0' || text[i] > '9') return false;
  int v = atoi(text);
  if (v > 254) return false;
  out = (uint8_t)v;
  return true;
}

void Writer::raw(const char* s) {
  size_t k = strlen(s);
  if (n_ + k + 1 > cap_) {
    overflow_ = true;
    return;
  }
  memcpy(buf_ + n_, s, k + 1);
  n_ += k;
}

void Writer::word(const char* w) {
  if (n_ > 0) raw(" ");
  raw(w);
}

void Writer::number(float v, uint8_t decimals) {
  char tmp[24];
#ifdef __AVR__
  dtostrf(v, 0, decimals, tmp);
#else
  snprintf(tmp, sizeof tmp, "%.*f", (int)decimals, (double)v);
#endif
  word(tmp);
}

void Writer::integer(long v) {
  char tmp[16];
  char* p = tmp + sizeof tmp;
  *--p = 0;
  unsigned long m = v < 0 ? 0UL - (unsigned long)v : (unsigned long)v;
  do {
    *--p = (char)('0' + m % 10);
    m /= 10;
  } while (m);
  if (v < 0) *--p = '-';
  word(p);
}

size_t Writer::finish() {
  static const char hex[] = "0123456789ABCDEF";
  uint8_t c = checksum(buf_, n_);
  char tail[5] = {'*', hex[c >> 4], hex[c & 15], '\n', 0};
  raw(tail);
  if (overflow_ || n_ > kMaxLine) return 0;
  return n_;
}

}  // namespace parolab
