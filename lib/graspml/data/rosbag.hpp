#pragma once
/// ROS 1 bag files (format 2.0, http://wiki.ros.org/Bags/Format/2.0) for
/// `grasp-ml ingest`: a record reader written from the format description
/// (uncompressed, bz2 and lz4 chunks), deserialisers for the few message
/// layouts a tactile grasp recording needs (sensor_msgs/JointState,
/// tactile_msgs/TactileState, schunk_sdh/TactileSensor, std_msgs String /
/// Bool / integers), and the conversion of a bag into grasp sequences:
/// grasp boundaries from an event topic or a time-gap rule, labels from a
/// topic or a side CSV, joints aligned to each tactile frame.
///
/// Why not librosbag: Debian's librosbag-dev pulls in the ROS client stack
/// (roscpp, Boost, console bridge, …) to read a format that is a few record
/// types; a reader of its own keeps grasp-ml free of ROS and is fuzzed like
/// every other reader (docs/rosbag.md).
#include <cstdint>
#include <functional>
#include <istream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "graspml/data/grasp_sequence.hpp"
#include "graspml/data/hand_spec.hpp"

namespace graspml::data::rosbag {

/// The 13 bytes a ROS bag of format 2.0 starts with.
inline constexpr std::string_view kBagMagic = "#ROSBAG V2.0\n";
/// Largest uncompressed chunk accepted (rosbag's default chunk is 768 KiB);
/// a larger declared size is treated as a corrupt header, not allocated.
inline constexpr std::uint32_t kMaxChunkBytes = 256u << 20;

/// ROS time: seconds and nanoseconds since the epoch.
struct RosTime {
  std::uint32_t sec = 0, nsec = 0;
  std::int64_t ns() const { return static_cast<std::int64_t>(sec) * 1000000000 + nsec; }
  double seconds() const { return static_cast<double>(sec) + nsec * 1e-9; }
};

/// A connection record: one topic published with one message type.
struct Connection {
  std::uint32_t id = 0;
  std::string topic;
  std::string type;                ///< e.g. "sensor_msgs/JointState"
  std::string md5sum;              ///< of the message definition (32 hex digits, or "*")
  std::string message_definition;  ///< full text, dependencies included
  std::string callerid;
};

/// A message data record as handed to the visitor; `data` is valid only
/// during the call.
struct MessageRecord {
  const Connection* connection = nullptr;
  RosTime time;                          ///< when the recorder received it
  std::span<const std::uint8_t> data;    ///< serialized message
  std::string where;                     ///< "file: chunk at byte N, record at offset M" for messages
};

/// Record header fields ("name=value" pairs, values are raw bytes).
using HeaderFields = std::map<std::string, std::string>;

/// Parse a record header (a sequence of uint32-length-prefixed name=value
/// fields). Throws DataError(where) on a field length past the header's end,
/// a field without '=' or a repeated name.
HeaderFields parse_header_fields(std::span<const std::uint8_t> header, const std::string& where);

/// Sequential reader of a whole bag. Needs no index, so bags whose recording
/// was cut (index_pos 0, "unindexed") read as well as closed ones, up to
/// their last complete record.
class BagReader {
 public:
  /// Reads the magic; `name` is used in messages. A non-seekable stream is
  /// read into memory first.
  BagReader(std::istream& in, std::string name);

  /// Visit every message data record in file order. Throws DataError naming
  /// the file and the byte offset of the bad record for: truncated records,
  /// header field lengths past their header, missing or wrongly sized header
  /// fields, unknown ops, unknown compression, chunks that do not inflate to
  /// their declared size, messages on connections never declared.
  void for_each_message(const std::function<void(const MessageRecord&)>& visit);

  /// Connections seen so far (all of them after for_each_message).
  const std::map<std::uint32_t, Connection>& connections() const { return connections_; }
  std::size_t chunk_count() const { return chunks_; }
  std::size_t message_count() const { return messages_; }

 private:
  void read_exact(void* out, std::size_t n);
  void handle_record(std::uint8_t op, const HeaderFields& h, std::span<const std::uint8_t> data,
                     const std::string& where, bool in_chunk,
                     const std::function<void(const MessageRecord&)>& visit);
  void read_chunk(const HeaderFields& h, std::span<const std::uint8_t> data, std::uint64_t chunk_pos,
                  const std::string& where, const std::function<void(const MessageRecord&)>& visit);

  std::istream* in_;
  std::string name_;
  std::string memory_;  // whole input when the stream cannot seek
  std::unique_ptr<std::istream> memory_stream_;
  std::uint64_t size_ = 0, pos_ = 0;
  std::map<std::uint32_t, Connection> connections_;
  std::size_t chunks_ = 0, messages_ = 0;
};

// ------------------------------------------------------------------ message layouts

/// std_msgs/Header.
struct Header {
  std::uint32_t seq = 0;
  RosTime stamp;
  std::string frame_id;
};

/// sensor_msgs/JointState: name[i] pairs with position[i] / velocity[i] /
/// effort[i]; any of the three arrays may be empty.
struct JointState {
  Header header;
  std::vector<std::string> name;
  std::vector<double> position, velocity, effort;
};

/// sensor_msgs/ChannelFloat32, the element of tactile_msgs/TactileState.
struct ChannelFloat32 {
  std::string name;
  std::vector<float> values;
};

/// tactile_msgs/TactileState (ubi-agni tactile_toolbox): named sensors with
/// their readings.
struct TactileState {
  Header header;
  std::vector<ChannelFloat32> sensors;
};

/// schunk_sdh/TactileMatrix: cells_y rows × cells_x columns, row-major
/// (tactile_array[y * cells_x + x], as the schunk_sdh DSA node fills it).
struct TactileMatrix {
  std::uint32_t matrix_id = 0;
  std::int16_t cells_x = 0, cells_y = 0;
  std::vector<std::int16_t> tactile_array;
};

/// schunk_sdh/TactileSensor.
struct TactileSensor {
  Header header;
  std::vector<TactileMatrix> tactile_matrix;
};

/// md5sums of the layouts above (what genpy / the ROS message generators
/// compute from their definitions); a connection of one of these types with
/// another md5sum has another layout.
inline constexpr std::string_view kJointStateMd5 = "3066dcd76a6cfaef579bd0f34173e9fd";
inline constexpr std::string_view kTactileStateMd5 = "020e883d18e5493681f0c782bf32f1d6";
inline constexpr std::string_view kTactileSensorMd5 = "c6176a03c00cccf1b8efd3037de0d45d";
inline constexpr std::string_view kStringMd5 = "992ce8a1687cec8c8bd883ec73ca41d1";
inline constexpr std::string_view kBoolMd5 = "8b94c1b53db61fb6aed406028ad6332a";

/// Deserialisers (little-endian, uint32 lengths before strings and arrays).
/// Each throws DataError(where, ...) naming the field and the byte at which
/// a message shorter than its declared fields ends, or the count of bytes
/// left over after the last field.
JointState decode_joint_state(std::span<const std::uint8_t> data, const std::string& where);
TactileState decode_tactile_state(std::span<const std::uint8_t> data, const std::string& where);
TactileSensor decode_tactile_sensor(std::span<const std::uint8_t> data, const std::string& where);
/// std_msgs/String.
std::string decode_string_msg(std::span<const std::uint8_t> data, const std::string& where);
/// std_msgs/Bool, Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64 by type name.
std::int64_t decode_integer_msg(std::string_view type, std::span<const std::uint8_t> data, const std::string& where);

// ------------------------------------------------------------------ bag -> grasps

enum class TactileLayout { TactileState, TactileSensor };
enum class TimeSource { Header, Bag };
enum class Alignment { Previous, Nearest };

/// One tactile topic and the hand sensors it carries.
struct TactileTopic {
  std::string topic;
  std::optional<TactileLayout> layout;  ///< unset: from the connection's type
  /// hand sensor -> ROS sensor name (TactileState) or matrix_id (TactileSensor, decimal).
  std::map<std::string, std::string> sensors;
};

/// The "rosbag" section of an ingest mapping (configs/ingest/rosbag_*.json,
/// docs/rosbag.md).
struct RosbagMapping {
  std::vector<TactileTopic> tactile;
  std::string clock;                 ///< tactile topic whose messages are the samples; default: the first
  std::string joint_topic;           ///< sensor_msgs/JointState; empty if the hand has no joints
  std::string joint_field = "position";  ///< position | velocity | effort
  std::map<std::string, std::string> joint_names;  ///< hand joint -> ROS joint name (default: same name)
  std::map<std::string, double> joint_scale;       ///< hand joint -> factor (e.g. 1000 for m -> mm)
  TimeSource time = TimeSource::Header;
  bool relative_time = true;         ///< time_origin "grasp": seconds since the grasp's first sample
  Alignment align = Alignment::Previous;
  double max_skew = 0.1;             ///< seconds between a frame and its aligned sample, at most
  bool drop_unaligned = false;       ///< on_missing "drop" (else "error")
  // grasp boundaries: an event topic, or a gap rule
  std::string event_topic;
  std::string begin_value = "begin", end_value = "end";
  bool drop_unterminated = false;
  double gap = 0;                    ///< > 0: a gap longer than this between frames starts a new grasp
  std::size_t min_frames = 1;
  // labels: a topic or a side file (CSV grasp_index,label[,object,object_class,strategy])
  std::string label_topic;
  std::string label_file;            ///< may use {bag_dir}, {bag_stem}
  std::string id_pattern = "{session}_{index}";
  std::string object, object_class, strategy;
  bool check_md5 = true;

  /// Parse and check the section itself; `where` names the mapping file.
  static RosbagMapping from_json(const nlohmann::json& j, const std::string& where);
};

/// Read a bag and call `sink` with each grasp in time order, after the whole
/// bag has been read and checked (a bad bag yields no sequence at all).
/// Sequence ids follow `id_pattern` ({session}, {index} 0-based); the
/// session is `default_session`. Throws DataError naming the file and byte
/// offset / topic, or the mapping for names the hand does not have.
void ingest_rosbag(std::istream& in, const std::string& name, const HandSpec& hand, const RosbagMapping& mapping,
                   const std::string& default_session, const std::function<void(GraspSequence&&)>& sink);

}  // namespace graspml::data::rosbag
