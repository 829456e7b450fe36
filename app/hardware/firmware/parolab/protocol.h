// ParoLab controller line protocol v2 (app/hardware/PROTOCOL.md): framing only.
// Plain C++ (no Arduino headers) so the same code builds for the AVR and for the host test.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace parolab {

const uint8_t kProtocolVersion = 2;
const size_t kMaxLine = 256;  // bytes per line, checksum and newline included
const uint8_t kMaxArgs = 24;

// CRC-8 generator x^8 + x^2 + x + 1 (CRC-8/SMBUS: initial value 0, MSB first, no final XOR).
const uint8_t kCrc8Poly = 0x07;

// CRC-8 of the n bytes at s (a swap of two bytes changes it; an XOR of the bytes would not).
uint8_t checksum(const char* s, size_t n);

struct Request {
  const char* seq;  // "0".."255"
  const char* verb;
  const char* args[kMaxArgs];
  uint8_t nargs;
};

// Checks the checksum and splits `line` (no newline, NUL-terminated) in place.
// Returns nullptr on success, or the error code to send with seq "-" ("CSUM", "ARGS").
const char* parse(char* line, Request& req);

// A finite float in `text` (the whole token), or false.
bool parseFloat(const char* text, float& out);
// A joint index "0".."254", or false.
bool parseIndex(const char* text, uint8_t& out);

// Builds one reply line "<seq> <words...>*CK\n" in a fixed buffer.
class Writer {
 public:
  Writer(char* buf, size_t cap) : buf_(buf), cap_(cap), n_(0), overflow_(false) { buf_[0] = 0; }
  void word(const char* w);  // adds a space before every word but the first
  void number(float v, uint8_t decimals = 4);
  void integer(long v);
  // Appends "*CK\n" and returns the line length (0 if it did not fit).
  size_t finish();
  const char* data() const { return buf_; }

 private:
  void raw(const char* s);
  char* buf_;
  size_t cap_;
  size_t n_;
  bool overflow_;
};

}  // namespace parolab
