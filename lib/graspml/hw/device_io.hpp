#pragma once
/// POSIX transports of the vendor drivers: a raw serial port (termios) and a
/// TCP client, both non-blocking with explicit timeouts, so that a device that
/// stops answering is noticed instead of blocking the recorder forever.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

namespace graspml::hw {

/// Open `path` as a raw 8N1 serial port at `baud` (termios, no echo, no
/// line discipline) and flush what is pending. Throws IoError naming the
/// device and the reason (missing, permission, not a terminal).
int open_serial(const std::string& path, int baud, const std::string& device_name);
/// Connect to HOST:PORT within `timeout_s`. Throws IoError naming the device.
int tcp_connect(const std::string& host, int port, double timeout_s, const std::string& device_name);

enum class ReadStatus { Data, Timeout, Closed };
/// Read what is available (at most `buf.size()` bytes), waiting up to
/// `timeout_s` for the first byte. `got` receives the count. EINTR counts as
/// a timeout so that a stop request is noticed.
ReadStatus read_some(int fd, std::span<std::uint8_t> buf, double timeout_s, std::size_t& got);
/// Write everything within `timeout_s`; false when the peer is gone or slow.
bool write_all(int fd, std::span<const std::uint8_t> bytes, double timeout_s);
/// Discard buffered input of a serial port.
void flush_input(int fd);
/// "host:port" -> (host, port); throws UsageError naming `what`. Port 0
/// (the system picks one) only with `allow_any_port`, for listening.
void parse_host_port(const std::string& text, std::string& host, int& port, const std::string& what,
                     bool allow_any_port = false);
/// Listen on IPv4 "HOST:PORT" ("localhost" is 127.0.0.1; port 0 lets the
/// system pick a free one) for one connection. Returns the listening socket;
/// `bound` receives "HOST:PORT" as bound, with the real port. UsageError
/// naming `what` for a bad endpoint, IoError when the bind fails.
int tcp_listen(const std::string& host_port, const std::string& what, std::string& bound, int& bound_port);

}  // namespace graspml::hw
