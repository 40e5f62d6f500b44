#include "safeteleop/bridge/dds.hpp"

#include <cctype>
#include <map>
#include <memory>
#include <mutex>

#include "dds_entities.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::bridge {

const char* to_string(DdsQos qos) noexcept {
  switch (qos) {
    case DdsQos::reliable:
      return "reliable";
    case DdsQos::sensor:
      return "sensor";
  }
  return "?";
}

namespace {

/// 'text' (built without operator+, which g++ 12 warns about falsely under -Wrestrict).
std::string quoted(std::string_view text) {
  std::string out;
  out.reserve(text.size() + 2);
  out.push_back('\'');
  out.append(text);
  out.push_back('\'');
  return out;
}

bool valid_token_char(char c) noexcept {
  return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
}

/// A ROS 2 name ("/a/b" or "a/b"), checked as rcl does for topic names and namespaces (no '~' substitution).
void check_ros_name(std::string_view name, std::string_view field, bool is_namespace) {
  const std::string got = quoted(name);
  if (is_namespace && name.empty()) return;
  require(!name.empty(), field, "must not be empty", got);
  if (is_namespace) require(name.front() == '/', field, "a namespace must start with '/'", got);
  require(name.back() != '/', field, "must not end with '/'", got);
  require(name.find("//") == std::string_view::npos, field, "must not contain '//'", got);
  bool token_start = true;
  for (const char c : name) {
    if (c == '/') {
      token_start = true;
      continue;
    }
    require(valid_token_char(c), field, "may contain only letters, digits, '_' and '/'", got);
    require(!(token_start && std::isdigit(static_cast<unsigned char>(c))), field,
            "a name token must not start with a digit", got);
    token_start = false;
  }
}

/// One Cyclone domain per domain id in a process, made with the configuration of the first participant,
/// deleted with the last one.
struct DomainEntry {
  dds_entity_t handle = 0;
  int users = 0;
  std::string config;
};
std::mutex g_domains_mutex;
std::map<int, DomainEntry>& domains() {
  static std::map<int, DomainEntry> map;
  return map;
}

}  // namespace

void DdsOptions::validate() const {
  require(domain_id >= 0 && domain_id <= 232, "dds.domain_id", "must be in [0, 232] (RTPS port mapping)",
          domain_id);
  check_ros_name(ros_namespace, "dds.namespace", true);
  require(!(loopback_only && !network_interface.empty()), "dds.interface",
          "cannot be set together with dds.loopback_only", quoted(network_interface));
  for (const char c : network_interface)
    require(std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '.' || c == ':' || c == '-' || c == '_',
            "dds.interface", "must be an interface name or an IP address", quoted(network_interface));
}

void check_ros_topic_name(std::string_view name, std::string_view field) {
  check_ros_name(name, field, false);
}

std::string cyclone_config(const DdsOptions& options) {
  if (options.loopback_only) {
    // Unicast discovery to the participant indices 0..20 of 127.0.0.1 (the RTPS well-known ports of each).
    // SPDP every 0.2 s (Cyclone's default is slower): a participant that starts while we run, and whose first
    // announcement our answer missed, is found within 0.26 s instead of ~1 s (measured against Fast DDS).
    return "<CycloneDDS><Domain Id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/>"
           "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
           "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>20</MaxAutoParticipantIndex>"
           "<SPDPInterval>0.2s</SPDPInterval>"
           "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";
  }
  if (!options.network_interface.empty()) {
    const bool address = options.network_interface.find_first_of(".:") != std::string::npos;
    return std::string("<CycloneDDS><Domain Id=\"any\"><General><Interfaces><NetworkInterface ") +
           (address ? "address=\"" : "name=\"") + options.network_interface +
           "\"/></Interfaces></General></Domain></CycloneDDS>";
  }
  return {};
}

DdsParticipant::DdsParticipant(const DdsOptions& options) : options_(options) {
  options_.validate();
  const std::string config = cyclone_config(options_);
  {
    const std::lock_guard lock(g_domains_mutex);
    DomainEntry& entry = domains()[options_.domain_id];
    if (entry.users == 0) {
      if (!config.empty()) {
        entry.handle = dds_create_domain(static_cast<dds_domainid_t>(options_.domain_id), config.c_str());
        if (entry.handle < 0) {
          const dds_return_t rc = entry.handle;
          domains().erase(options_.domain_id);
          throw InvalidArgument(std::string("dds: could not create DDS domain ") +
                                std::to_string(options.domain_id) + ": " + dds_strretcode(rc));
        }
      }
      entry.config = config;
    } else {
      require(entry.config == config, "dds",
              "a second participant of this domain needs the same configuration", options_.domain_id);
    }
    ++entry.users;
    domain_ = entry.handle;
  }
  participant_ = dds_create_participant(static_cast<dds_domainid_t>(options_.domain_id), nullptr, nullptr);
  if (participant_ < 0) {
    const dds_return_t rc = participant_;
    release();
    throw InvalidArgument(std::string("dds: could not create a participant on domain ") +
                          std::to_string(options.domain_id) + ": " + dds_strretcode(rc));
  }
}

DdsParticipant::~DdsParticipant() { release(); }

void DdsParticipant::release() noexcept {
  if (participant_ > 0) dds_delete(participant_);
  participant_ = 0;
  const std::lock_guard lock(g_domains_mutex);
  auto it = domains().find(options_.domain_id);
  if (it != domains().end() && --it->second.users == 0) {
    if (it->second.handle > 0) dds_delete(it->second.handle);
    domains().erase(it);
  }
}

std::string DdsParticipant::dds_topic(std::string_view ros_name, std::string_view field) const {
  check_ros_name(ros_name, field, false);
  if (ros_name.front() == '/') return "rt" + std::string(ros_name);
  return "rt" + options_.ros_namespace + "/" + std::string(ros_name);
}

namespace dds {

dds_qos_t* make_qos(DdsQos profile) {
  dds_qos_t* q = dds_create_qos();
  if (profile == DdsQos::reliable) {
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 10);
  } else {
    dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 5);
  }
  dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(q, 1, &xcdr1);
  return q;
}

dds_entity_t make_topic(const DdsParticipant& participant, const dds_topic_descriptor_t& descriptor,
                        const std::string& dds_name, std::string_view field) {
  const dds_entity_t topic =
      dds_create_topic(participant.handle(), &descriptor, dds_name.c_str(), nullptr, nullptr);
  if (topic < 0) throw_entity_error(field, "could not create", dds_name, topic);
  return topic;
}

const dds_topic_descriptor_t& px4_v1_14_descriptor(const dds_topic_descriptor_t& generated,
                                                   const char* type_name) {
  static std::mutex mutex;
  static std::map<const dds_topic_descriptor_t*, std::unique_ptr<dds_topic_descriptor_t>> copies;
  const std::lock_guard lock(mutex);
  auto& copy = copies[&generated];
  if (!copy) {
    copy = std::make_unique<dds_topic_descriptor_t>(generated);
    copy->m_typename = type_name;
  }
  return *copy;
}

void throw_entity_error(std::string_view field, const char* what, const std::string& name, dds_return_t rc) {
  throw InvalidArgument(std::string(field) + ": " + what + " DDS topic '" + name +
                        "': " + dds_strretcode(rc));
}

}  // namespace dds
}  // namespace safeteleop::bridge
