// The launcher on one host of a deployment that spans several (`spacemind launch FILE --host NAME`):
// which part is its own, the DDS transport towards the other hosts (a profile with every host's
// address as a discovery peer, for Fast DDS and for Cyclone DDS), and whether the others answer.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/ip.h>
#include <netinet/ip_icmp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <string>

#include "launcher_impl.hpp"
#include "spacemind/atomic_file.hpp"
#include "spacemind/cli.hpp"

namespace sm::launch_impl {

namespace {

std::uint16_t icmp_checksum(const void* data, std::size_t n) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::uint32_t sum = 0;
  for (std::size_t i = 0; i + 1 < n; i += 2) sum += static_cast<std::uint32_t>(p[i] << 8 | p[i + 1]);
  if (n % 2) sum += static_cast<std::uint32_t>(p[n - 1] << 8);
  while (sum >> 16) sum = (sum & 0xffff) + (sum >> 16);
  return htons(static_cast<std::uint16_t>(~sum));
}

}  // namespace

std::optional<double> icmp_echo_ms(const std::string& address, int timeout_ms, bool* no_socket) {
  *no_socket = false;
  sockaddr_in to{};
  to.sin_family = AF_INET;
  if (::inet_pton(AF_INET, address.c_str(), &to.sin_addr) != 1) return std::nullopt;
  bool raw = false;
  int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, IPPROTO_ICMP);  // unprivileged ping, where allowed
  if (fd < 0) {
    fd = ::socket(AF_INET, SOCK_RAW | SOCK_CLOEXEC, IPPROTO_ICMP);  // root or CAP_NET_RAW
    raw = true;
  }
  if (fd < 0) {
    *no_socket = true;
    return std::nullopt;
  }
  icmphdr h{};
  h.type = ICMP_ECHO;
  h.un.echo.id = htons(static_cast<std::uint16_t>(::getpid()));
  h.un.echo.sequence = htons(1);
  h.checksum = icmp_checksum(&h, sizeof h);
  const auto sent = std::chrono::steady_clock::now();
  if (::sendto(fd, &h, sizeof h, 0, reinterpret_cast<sockaddr*>(&to), sizeof to) != static_cast<ssize_t>(sizeof h)) {
    ::close(fd);
    return std::nullopt;
  }
  const auto deadline = sent + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) break;
    pollfd pfd{fd, POLLIN, 0};
    if (::poll(&pfd, 1, static_cast<int>(left)) <= 0) break;
    std::uint8_t buf[512];
    sockaddr_in from{};
    socklen_t len = sizeof from;
    const ssize_t n = ::recvfrom(fd, buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &len);
    if (n <= 0 || from.sin_addr.s_addr != to.sin_addr.s_addr) continue;
    std::size_t off = 0;
    if (raw) off = static_cast<std::size_t>((buf[0] & 0x0f) * 4);  // a raw socket hands us the IP header too
    if (static_cast<std::size_t>(n) < off + sizeof(icmphdr)) continue;
    icmphdr r;
    std::memcpy(&r, buf + off, sizeof r);
    if (r.type != ICMP_ECHOREPLY) continue;
    ::close(fd);
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - sent).count();
  }
  ::close(fd);
  return std::nullopt;
}

bool Launcher::select_host(std::string* error) {
  std::vector<std::string> names;
  for (const auto& h : d_.hosts) names.push_back(h.name);
  if (d_.hosts.empty()) {
    if (opt_.host.empty()) return true;
    *error = "--host " + opt_.host + ": " + opt_.deployment_file + " declares no <host> (it runs on one host: leave --host out)";
    return false;
  }
  std::string all;
  for (const auto& n : names) all += (all.empty() ? "" : ", ") + n;
  if (opt_.host.empty()) {
    *error = d_.name + " spans hosts " + all + ": give --host NAME for the part this host runs (spacemind validate shows which is where)";
    return false;
  }
  if (!d_.host(opt_.host)) {
    const std::string near = cli::closest(opt_.host, names);
    *error = "--host " + opt_.host + ": no such host in " + opt_.deployment_file + (near.empty() ? "" : " (did you mean " + near + "?)") +
             "; hosts: " + all;
    return false;
  }
  status_.host = opt_.host;
  for (const auto& h : d_.hosts)
    if (h.name != opt_.host) status_.peers.push_back({h.name, h.address, "unchecked", -1});
  return true;
}

// Fast DDS and Cyclone DDS profiles for this host: the `tuned` transport (shared memory between this
// host's processes, UDP on every interface), discovery to every host's address (initial peers,
// participant ids 0..63 as the launcher hands them out) or by multicast.
bool Launcher::write_host_profiles(std::string* error) {
  if (d_.hosts.empty() || d_.transport != "tuned") return true;  // one host, or the user's own profile file
  const HostDecl* self = d_.host(opt_.host);
  const bool peers = d_.discovery == "peers";
  std::string locators, cyclone_peers;
  for (const auto& h : d_.hosts) {
    locators += "            <locator><udpv4><address>" + h.address + "</address></udpv4></locator>\n";
    cyclone_peers += "        <Peer address=\"" + h.address + "\"/>\n";
  }
  const std::string fast =
      "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n"
      "<!-- Written by spacemind launch for host " +
      self->name + " of deployment " + d_.name +
      ". -->\n"
      "<dds xmlns=\"http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles\">\n  <profiles>\n    <transport_descriptors>\n"
      "      <transport_descriptor><transport_id>sm_shm</transport_id><type>SHM</type>"
      "<segment_size>33554432</segment_size></transport_descriptor>\n"
      "      <transport_descriptor><transport_id>sm_udp</transport_id><type>UDPv4</type>"
      "<sendBufferSize>4194304</sendBufferSize><receiveBufferSize>4194304</receiveBufferSize>"
      "<maxInitialPeersRange>64</maxInitialPeersRange></transport_descriptor>\n"
      "    </transport_descriptors>\n"
      "    <participant profile_name=\"spacemind\" is_default_profile=\"true\">\n      <rtps>\n        <builtin>\n"
      "          <discovery_config><leaseDuration><sec>20</sec></leaseDuration>"
      "<leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement></discovery_config>\n" +
      (peers ? "          <metatrafficUnicastLocatorList><locator><udpv4><address>" + self->address +
                   "</address><port>0</port></udpv4></locator></metatrafficUnicastLocatorList>\n"
                   "          <initialPeersList>\n" +
                   locators + "          </initialPeersList>\n"
             : std::string()) +
      "        </builtin>\n        <useBuiltinTransports>false</useBuiltinTransports>\n"
      "        <userTransports><transport_id>sm_shm</transport_id><transport_id>sm_udp</transport_id></userTransports>\n"
      "      </rtps>\n    </participant>\n  </profiles>\n</dds>\n";
  const std::string cyclone =
      "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n"
      "<!-- Written by spacemind launch for host " +
      self->name + " of deployment " + d_.name +
      ". -->\n"
      "<CycloneDDS xmlns=\"https://cdds.io/config\">\n  <Domain id=\"any\">\n    <General>\n"
      "      <Interfaces><NetworkInterface address=\"" +
      self->address + "\"/></Interfaces>\n      <AllowMulticast>" + (peers ? "false" : "true") +
      "</AllowMulticast>\n      <MaxMessageSize>65500B</MaxMessageSize>\n    </General>\n"
      "    <Internal><SocketReceiveBufferSize min=\"4MB\"/><SocketSendBufferSize min=\"4MB\"/>"
      "<Watermarks><WhcHigh>64MB</WhcHigh></Watermarks></Internal>\n" +
      (peers ? "    <Discovery>\n      <ParticipantIndex>auto</ParticipantIndex>\n      "
               "<MaxAutoParticipantIndex>63</MaxAutoParticipantIndex>\n"
               "      <Peers>\n" +
                   cyclone_peers + "      </Peers>\n    </Discovery>\n"
             : std::string()) +
      "  </Domain>\n</CycloneDDS>\n";
  const std::string fast_path = run_dir_ + "/fastdds_" + self->name + ".xml",
                    cyclone_path = run_dir_ + "/cyclonedds_" + self->name + ".xml";
  if (!files::write_atomic(fast_path, fast, error) || !files::write_atomic(cyclone_path, cyclone, error)) return false;
  transport_.fastdds_profile = fast_path;
  transport_.cyclonedds_uri = "file://" + cyclone_path;
  log_.info("transport for host " + self->name + " (" + self->address + "): " + (peers ? "discovery peers" : "multicast discovery") +
            " towards " + std::to_string(d_.hosts.size() - 1) + " other host(s); profile " + fast_path);
  return true;
}

// Echo requests to the other hosts that have not answered yet; each change is logged once.
void Launcher::check_peers() {
  bool changed = false;
  for (auto& p : status_.peers) {
    if (p.reachable == "yes") continue;
    bool no_socket = false;
    const auto rtt = icmp_echo_ms(p.address, 500, &no_socket);
    const std::string now = rtt ? "yes" : no_socket ? "unknown" : "no";
    if (rtt) p.rtt_ms = *rtt;
    if (now == p.reachable) continue;
    if (now == "yes")
      log_.info("host " + p.name + " (" + p.address + ") reachable: echo in " + std::to_string(*rtt).substr(0, 5) + " ms");
    else if (now == "no")
      log_.warn("host " + p.name + " (" + p.address + ") does not answer yet: its part of the deployment cannot be reached");
    else
      log_.warn("host " + p.name + " (" + p.address +
                "): reachability unknown (no ICMP socket: needs root, CAP_NET_RAW or ping_group_range)");
    changed = true;
    p.reachable = now;
  }
  if (changed) publish_status();
  last_peer_check_ = Clock::now();
}

}  // namespace sm::launch_impl
