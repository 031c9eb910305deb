// Loopback capture for the encryption test: a raw AF_PACKET socket on `lo`
// reads every IPv4 UDP datagram sent to the port range of one DDS domain
// (RTPS: 7400 + 250 * domain .. + 250) for a fixed time and counts the
// datagrams whose payload contains a given string. Needs CAP_NET_RAW: exits
// 77 (ctest skip) saying so when the socket cannot be opened for lack of
// privilege. Prints "packets N bytes B matches M".
#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <netinet/ip.h>
#include <netinet/udp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string_view>
#include <vector>

int main(int argc, char** argv) {
  int domain = 0;
  double seconds = 5.0;
  std::string needle, ready_file;
  CLI::App app{"Counts loopback RTPS datagrams of one DDS domain that contain a string"};
  app.add_option("--domain", domain, "DDS domain id (port range 7400+250*domain, 250 ports)")->required();
  app.add_option("--seconds", seconds, "Capture time")->capture_default_str();
  app.add_option("--needle", needle, "String to look for in UDP payloads")->required();
  app.add_option("--ready-file", ready_file, "Created once the socket is capturing");
  CLI11_PARSE(app, argc, argv);
  if (needle.empty()) return std::fprintf(stderr, "--needle must not be empty\n"), 2;

  const int fd = socket(AF_PACKET, SOCK_DGRAM, htons(ETH_P_IP));  // cooked: starts at the IP header
  if (fd < 0) {
    if (errno == EPERM || errno == EACCES) {
      std::printf("SKIP: no raw packet socket (%s): capturing needs CAP_NET_RAW\n", std::strerror(errno));
      return 77;
    }
    return std::fprintf(stderr, "socket: %s\n", std::strerror(errno)), 1;
  }
  sockaddr_ll sll{};
  sll.sll_family = AF_PACKET;
  sll.sll_protocol = htons(ETH_P_IP);
  sll.sll_ifindex = static_cast<int>(if_nametoindex("lo"));
  if (sll.sll_ifindex == 0 || bind(fd, reinterpret_cast<sockaddr*>(&sll), sizeof sll) != 0)
    return std::fprintf(stderr, "bind to lo: %s\n", std::strerror(errno)), 1;
  if (!ready_file.empty()) {
    if (FILE* f = std::fopen(ready_file.c_str(), "w")) std::fclose(f);
  }

  const unsigned lo_port = 7400u + 250u * static_cast<unsigned>(domain), hi_port = lo_port + 250u;
  auto in_domain = [&](unsigned p) { return p >= lo_port && p < hi_port; };
  std::vector<unsigned char> buf(70000);
  std::uint64_t packets = 0, bytes = 0, matches = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    sockaddr_ll from{};
    socklen_t fl = sizeof from;
    const ssize_t n = recvfrom(fd, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr*>(&from), &fl);
    // Loopback shows each datagram twice (outgoing and incoming): keep one.
    if (n < static_cast<ssize_t>(sizeof(iphdr) + sizeof(udphdr)) || from.sll_pkttype == PACKET_OUTGOING)
      continue;
    const auto* ip = reinterpret_cast<const iphdr*>(buf.data());
    if (ip->version != 4 || ip->protocol != IPPROTO_UDP) continue;
    const std::size_t ihl = ip->ihl * 4u;
    if (static_cast<std::size_t>(n) < ihl + sizeof(udphdr)) continue;
    const auto* udp = reinterpret_cast<const udphdr*>(buf.data() + ihl);
    // Destination only: DDS receives on the domain's well-known ports, but
    // Fast DDS sends from ephemeral ports, which other domains' traffic may
    // use inside this range.
    if (!in_domain(ntohs(udp->dest))) continue;
    const std::string_view payload(reinterpret_cast<const char*>(buf.data() + ihl + sizeof(udphdr)),
                                   static_cast<std::size_t>(n) - ihl - sizeof(udphdr));
    packets++;
    bytes += payload.size();
    if (payload.find(needle) != std::string_view::npos) matches++;
  }
  close(fd);
  std::printf("packets %llu bytes %llu matches %llu\n", static_cast<unsigned long long>(packets),
              static_cast<unsigned long long>(bytes), static_cast<unsigned long long>(matches));
  return 0;
}
