#pragma once
/// The JSON-Lines bridge: a HandDriver fed by any external program (a ROS
/// node, a vendor SDK script) that writes one JSON object per line, on stdin
/// (`jsonl:-`) or over TCP (`jsonl:tcp://HOST:PORT`: grasp-ml listens there
/// and takes one connection). docs/bridge-protocol.md is the contract:
///
///   {"type":"begin", "id":"g1", "object":"cup", "object_class":"cylinder",
///    "strategy":"side", "pose":[x,y,z,qw,qx,qy,qz], "extra":{...}}
///   {"type":"sample", "t":0.01, "tactile":{"<sensor>":[rows*cols numbers] or
///    [[row], ...]}, "joints":[J numbers] or {"<joint>": value}}
///   {"type":"end", "label":"stable" | "unstable" | null}
///   {"type":"discard"}
///
/// Every line is validated against the hand spec. A bad line is reported
/// with its line number and skipped (default) or ends the recording
/// (`stop_on_bad_line`); grasps already recorded stay in the file. A grasp
/// that ends without a label is labelled by the operator on the terminal
/// (stable / unstable / discard), as the thesis labelled real grasps by
/// lifting them; without a terminal it stays unlabelled.
#include <cstdio>
#include <functional>
#include <memory>
#include <string>

#include "graspml/hw/hand_driver.hpp"

namespace graspml::hw {

struct JsonlOptions {
  std::string endpoint = "-";  ///< "-" (stdin) or "tcp://HOST:PORT"
  data::HandSpec hand;
  bool stop_on_bad_line = false;
  std::string session;         ///< stored with every grasp; default "bridge"
  /// Where warnings about skipped lines go (default: stderr).
  std::function<void(const std::string&)> warn;
  /// Operator terminal for unlabelled grasps; default /dev/tty when it opens.
  std::string tty = "/dev/tty";
};

class JsonlDriver : public HandDriver {
 public:
  explicit JsonlDriver(JsonlOptions opt);
  ~JsonlDriver() override;
  const data::HandSpec& hand() const override { return opt_.hand; }
  std::string name() const override { return "jsonl:" + opt_.endpoint; }
  std::optional<std::size_t> grasp_count() const override { return std::nullopt; }
  GraspResult record_grasp(std::size_t index) override;
  /// Lines skipped as invalid so far.
  std::size_t bad_lines() const { return bad_lines_; }
  /// The TCP port actually listened on (useful with port 0), or 0 for stdin.
  int port() const { return port_; }

 private:
  bool next_line(std::string& line);  ///< false at end of stream or on a stop request
  data::Label ask_operator(const data::GraspSequence& g, bool& discard);
  JsonlOptions opt_;
  int fd_ = 0, listen_fd_ = -1, port_ = 0;
  bool own_fd_ = false, eof_ = false;
  std::string buf_;
  std::size_t line_no_ = 0, bad_lines_ = 0, auto_id_ = 0;
};

}  // namespace graspml::hw
