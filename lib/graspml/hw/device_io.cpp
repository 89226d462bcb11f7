#include "graspml/hw/device_io.hpp"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cstring>

#include "graspml/util/error.hpp"

namespace graspml::hw {
namespace {

speed_t baud_constant(int baud) {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
  }
  throw UsageError("serial baud rate " + std::to_string(baud) + " is not supported (use 115200)");
}

int ms(double s) { return s <= 0 ? 0 : static_cast<int>(s * 1000.0 + 0.5); }

}  // namespace

int open_serial(const std::string& path, int baud, const std::string& device_name) {
  const speed_t sp = baud_constant(baud);
  int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0)
    throw IoError(device_name + ": cannot open serial port '" + path + "': " + std::strerror(errno) +
                  " (check the cable and the dsa= path)");
  termios t{};
  if (!::isatty(fd) || ::tcgetattr(fd, &t) != 0) {
    ::close(fd);
    throw IoError(device_name + ": '" + path + "' is not a serial port (tcgetattr failed)");
  }
  ::cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~(CSTOPB | CRTSCTS);
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  ::cfsetispeed(&t, sp);
  ::cfsetospeed(&t, sp);
  if (::tcsetattr(fd, TCSANOW, &t) != 0) {
    int e = errno;
    ::close(fd);
    throw IoError(device_name + ": cannot configure serial port '" + path + "': " + std::strerror(e));
  }
  ::tcflush(fd, TCIOFLUSH);
  return fd;
}

int tcp_connect(const std::string& host, int port, double timeout_s, const std::string& device_name) {
  const std::string where = device_name + " at " + host + ":" + std::to_string(port);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  if (int rc = ::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res); rc != 0)
    throw IoError(where + ": cannot resolve host: " + ::gai_strerror(rc));
  std::string last = "no address";
  for (addrinfo* a = res; a; a = a->ai_next) {
    int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, a->ai_protocol);
    if (fd < 0) continue;
    int rc = ::connect(fd, a->ai_addr, a->ai_addrlen);
    if (rc != 0 && errno == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      const int pr = ::poll(&p, 1, ms(timeout_s));
      if (pr == 1) {
        int err = 0;
        socklen_t len = sizeof err;
        ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
        rc = err == 0 ? 0 : -1;
        errno = err;
      } else {
        rc = -1;
        if (pr == 0) errno = ETIMEDOUT;
      }
    }
    if (rc == 0) {
      int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      ::freeaddrinfo(res);
      return fd;
    }
    last = std::strerror(errno);
    ::close(fd);
  }
  ::freeaddrinfo(res);
  throw IoError(where + ": cannot connect: " + last + " (check the wsg= address and that the gripper is on)");
}

ReadStatus read_some(int fd, std::span<std::uint8_t> buf, double timeout_s, std::size_t& got) {
  got = 0;
  pollfd p{fd, POLLIN, 0};
  int rc = ::poll(&p, 1, ms(timeout_s));
  if (rc == 0) return ReadStatus::Timeout;
  if (rc < 0) return errno == EINTR ? ReadStatus::Timeout : ReadStatus::Closed;
  ssize_t n = ::read(fd, buf.data(), buf.size());
  if (n > 0) {
    got = static_cast<std::size_t>(n);
    return ReadStatus::Data;
  }
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) return ReadStatus::Timeout;
  return ReadStatus::Closed;
}

bool write_all(int fd, std::span<const std::uint8_t> bytes, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(timeout_s));
  std::size_t done = 0;
  while (done < bytes.size()) {
    ssize_t n = ::send(fd, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == ENOTSOCK) n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return false;
    double left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) return false;
    pollfd p{fd, POLLOUT, 0};
    ::poll(&p, 1, ms(left));
  }
  return true;
}

void flush_input(int fd) { ::tcflush(fd, TCIFLUSH); }

void parse_host_port(const std::string& text, std::string& host, int& port, const std::string& what,
                     bool allow_any_port) {
  auto colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size())
    throw UsageError(what + " '" + text + "': expected HOST:PORT, e.g. 192.168.1.20:1000");
  host = text.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  try {
    std::size_t pos = 0;
    port = std::stoi(text.substr(colon + 1), &pos);
    if (pos != text.size() - colon - 1 || port < (allow_any_port ? 0 : 1) || port > 65535)
      throw std::invalid_argument("port");
  } catch (const std::exception&) {
    throw UsageError(what + " '" + text + "': the port must be a number " + (allow_any_port ? "0" : "1") +
                     "..65535");
  }
}

int tcp_listen(const std::string& host_port, const std::string& what, std::string& bound, int& bound_port) {
  std::string host;
  int port = 0;
  parse_host_port(host_port, host, port, what, true);
  if (host == "localhost") host = "127.0.0.1";
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1)
    throw UsageError(what + " '" + host_port + "': the host must be an IPv4 address");
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw IoError(what + ": socket(): " + std::strerror(errno));
  int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 || ::listen(fd, 1) != 0) {
    const std::string e = std::strerror(errno);
    ::close(fd);
    throw IoError(what + ": cannot listen on " + host_port + ": " + e);
  }
  socklen_t len = sizeof(addr);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  bound_port = ntohs(addr.sin_port);
  bound = host + ":" + std::to_string(bound_port);
  return fd;
}

}  // namespace graspml::hw
