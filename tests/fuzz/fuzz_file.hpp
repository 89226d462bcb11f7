#pragma once
// Readers that take a path get the fuzz input through a file in /dev/shm
// (memory-backed), rewritten for each input.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

inline std::string fuzz_input_file(const uint8_t* data, size_t size, const char* suffix) {
  static const std::string path = "/dev/shm/graspml-fuzz-" + std::to_string(::getpid()) + suffix;
  // A new file (new inode) per input, as a writer that renames into place
  // makes: the HDF5 preflight remembers files it checked by inode, size and
  // modification time, and a same-size rewrite within the clock's granularity
  // would otherwise look unchanged.
  ::unlink(path.c_str());
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size) std::fwrite(data, 1, size, f);
  std::fclose(f);
  return path;
}
