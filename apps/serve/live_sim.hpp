#pragma once
// The live flight of `safeteleop serve`: a flight::Flight stepped in real time on its own thread, with a
// person's stick (keyboard or gamepad, from any connected page) as the operator and the assistant in
// the loop. After every cycle it publishes one state frame (JSON) through a callback that must not
// block (the server only queues it); commands from the pages (method, pause, reset, load, mapping,
// save) are queued and applied between cycles. The sim thread never touches the network.
//
// Operator input: the page sends a stick deflection target h* in [-1, 1]^3 (x forward, y left, z up).
// The HMI mapping turns it into a_operator (Sec. 3.3), per axis, a_max = the acceleration limit and
// v_max = the velocity limit of that axis:
//   velocity (default): the stick sets a velocity reference v_ref = 0.8 v_max h*, a_h =
//     (v_ref − v) / tau, tau = 1 s, clipped to the acceleration box. This is the behaviour (3.14) is
//     chosen for — the vehicle's velocity follows the stick position — with the loop closed on the
//     measured velocity, so that a correction by the assistant leaves no offset: releasing the stick
//     brings the vehicle to rest, also after the assistant stopped it at a wall.
//   rate (thesis (3.14) exactly, operators::HmiMapping kVelocity): a_h = k_m dh/dt with k_m = v_max,
//     the virtual handle h moving towards h* at most a_max / k_m per second (a_h stays in the box);
//     in free flight v = k_m h + c, where c changes only when the assistant corrects; "stop" (Space,
//     gamepad A) re-anchors h = v / k_m.
//   position: a_h = a_max h* (a spring-centred joystick commanding acceleration).
// An input older than LiveOptions::input_timeout_s (page gone, tab frozen) counts as h* = 0, and so
// does the input of a page that disconnects.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "protocol.hpp"
#include "safeteleop/flight/flight.hpp"
#include "safeteleop/operator/hmi.hpp"

namespace safeteleop::serve {

struct LiveOptions {
  std::string scenario_path;           ///< the scenario flown first; its directory lists the others
  std::string out_dir = "runs/serve";  ///< where "save" writes (one sub-directory per save)
  double input_timeout_s = 1.0;        ///< stale input counts as zero
};

struct LiveStats {
  std::uint64_t cycles = 0;    ///< assistant cycles flown since start (all scenarios)
  std::uint64_t overruns = 0;  ///< cycles that started more than one period late
  std::uint64_t commands = 0;  ///< commands applied
};

class LiveSim {
 public:
  /// Sends `message` to every page (droppable = a state frame that may be dropped for a slow page).
  using Broadcast = std::function<void(std::shared_ptr<const std::string> message, bool droppable)>;
  /// Sends `message` to one page.
  using Reply = std::function<void(std::uint64_t client, std::shared_ptr<const std::string> message)>;

  /// Loads the scenario (throws InvalidArgument naming the file and key) and builds the flight.
  LiveSim(LiveOptions options, Broadcast broadcast, Reply reply);
  ~LiveSim();
  LiveSim(const LiveSim&) = delete;
  LiveSim& operator=(const LiveSim&) = delete;

  void start();
  void stop();

  // ---- thread-safe, called by the network thread ----
  void on_input(std::uint64_t client, const ClientMessage& input);
  void on_command(std::uint64_t client, const ClientMessage& command);
  void on_disconnect(std::uint64_t client);
  /// The description of the current scenario for a page (obstacles, limits, names): {"type":"hello"}.
  [[nodiscard]] std::shared_ptr<const std::string> hello() const;
  /// log.csv and summary.json of the flight since the last reset, exactly as `safeteleop run` writes.
  [[nodiscard]] std::string log_csv() const;
  [[nodiscard]] std::string summary_json() const;
  [[nodiscard]] LiveStats stats() const;
  /// Scenario names the page may load (file stems of *.yaml beside the first scenario).
  [[nodiscard]] const std::map<std::string, std::string>& catalogue() const noexcept { return catalogue_; }

 private:
  struct Command {
    std::uint64_t client = 0;
    ClientMessage message;
  };
  struct Input {
    Vec3 h = Vec3::Zero();
    std::uint64_t seq = 0;
    std::uint64_t client = 0;
    InputSource source = InputSource::keyboard;
    bool stop = false;
    std::int64_t received_ns = 0;
    double received_unix_ms = 0.0;  // wall clock, for the page's latency breakdown
  };

  void run();
  void apply(const Command& command);
  [[nodiscard]] Vec3 operator_command(const Input& input);
  void rebuild_hello();
  void restart_mapping();
  [[nodiscard]] std::string frame(const Input& input) const;
  void send_error(std::uint64_t client, const std::string& reason);

  LiveOptions options_;
  Broadcast broadcast_;
  Reply reply_;
  std::map<std::string, std::string> catalogue_;  // name -> path

  mutable std::mutex flight_mutex_;  // flight_, scenario_name_, hello_; held by the sim thread per cycle
  std::unique_ptr<flight::Flight> flight_;
  std::string scenario_name_;
  std::shared_ptr<const std::string> hello_;
  bool paused_ = false;
  Mapping mapping_ = Mapping::velocity;
  Vec3 handle_ = Vec3::Zero();                  // rate mapping: the virtual handle
  std::unique_ptr<operators::HmiMapping> hmi_;  // rate mapping: (3.14), rebuilt per flight
  double min_clearance_ = std::numeric_limits<double>::infinity();  // since the last reset / load

  mutable std::mutex input_mutex_;
  Input input_;
  std::vector<Command> commands_;

  std::mutex wake_mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::thread thread_;
  std::vector<std::thread> writers_;  // save: file writing off the sim thread

  std::atomic<std::uint64_t> cycles_{0}, overruns_{0}, commands_applied_{0};
};

}  // namespace safeteleop::serve
