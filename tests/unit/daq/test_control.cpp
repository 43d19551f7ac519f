// The control socket server through a real Unix socket: framing, malformed input, concurrent
// clients, permissions, stale and live socket files.
#include <gtest/gtest.h>

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <string>

#include "daq/core/control.hpp"

using namespace trolley::daq;
using nlohmann::json;

namespace {
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    char tmpl[] = "/tmp/trolley-ctl-XXXXXX";
    path = ::mkdtemp(tmpl);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

int connect_raw(const std::filesystem::path& p) {
  int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, p.c_str(), sizeof a.sun_path - 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  timeval tv{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  return fd;
}
void send_all(int fd, const std::string& s) {
  ASSERT_EQ(::send(fd, s.data(), s.size(), MSG_NOSIGNAL), static_cast<ssize_t>(s.size()));
}
std::string read_line(int fd) {
  std::string s;
  char c;
  while (::recv(fd, &c, 1, 0) == 1) {
    if (c == '\n') return s;
    s.push_back(c);
  }
  return s + "<EOF>";
}

struct Server {
  TempDir dir;
  std::atomic<int> calls{0};
  std::unique_ptr<ControlServer> srv;
  Server() {
    std::string error;
    srv = ControlServer::open(dir.path / "control.sock", "", 4,
                              [this](const json& req) {
                                ++calls;
                                return json{{"ok", true}, {"echo", req["cmd"]}};
                              },
                              error);
    EXPECT_TRUE(srv) << error;
    if (srv) srv->start();
  }
};
}  // namespace

TEST(DaqControl, RequestReplyAndIdEcho) {
  Server s;
  json reply;
  std::string error;
  ASSERT_TRUE(control_request(s.srv->path(), json{{"cmd", "status"}, {"id", 7}}, reply, error)) << error;
  EXPECT_EQ(reply["ok"], true);
  EXPECT_EQ(reply["echo"], "status");
  EXPECT_EQ(reply["id"], 7);
}

TEST(DaqControl, MalformedRequestsGetErrorsAndDoNotReachTheHandler) {
  Server s;
  int fd = connect_raw(s.srv->path());
  ASSERT_GE(fd, 0);
  send_all(fd, "{not json\n[1,2]\n{\"cmd\": 5}\n{\"command\":\"x\"}\n\xff\xfe\n{\"cmd\":\"ok\"}\n");
  for (const char* why : {"not valid JSON", "expected a JSON object", "missing string member",
                          "missing string member", "not valid JSON"}) {
    json r = json::parse(read_line(fd));
    EXPECT_EQ(r["ok"], false);
    EXPECT_NE(r["error"].get<std::string>().find(why), std::string::npos) << r.dump();
  }
  json r = json::parse(read_line(fd));
  EXPECT_EQ(r["ok"], true);
  EXPECT_EQ(s.calls.load(), 1);
  ::close(fd);
}

TEST(DaqControl, RequestSplitAcrossWritesAndPipelined) {
  Server s;
  int fd = connect_raw(s.srv->path());
  ASSERT_GE(fd, 0);
  send_all(fd, "{\"cmd\":");
  usleep(150000);
  send_all(fd, "\"a\"}\r\n{\"cmd\":\"b\"}\n");
  EXPECT_EQ(json::parse(read_line(fd))["echo"], "a");
  EXPECT_EQ(json::parse(read_line(fd))["echo"], "b");
  ::close(fd);
}

TEST(DaqControl, OverlongLineIsRefusedAndClosed) {
  Server s;
  int fd = connect_raw(s.srv->path());
  ASSERT_GE(fd, 0);
  std::string big(ControlServer::kMaxLine + 100, 'x');
  send_all(fd, big);
  json r = json::parse(read_line(fd));
  EXPECT_EQ(r["ok"], false);
  EXPECT_NE(r["error"].get<std::string>().find("longer than"), std::string::npos);
  EXPECT_EQ(read_line(fd), "<EOF>");
  EXPECT_EQ(s.calls.load(), 0);
  ::close(fd);
}

TEST(DaqControl, SecondConcurrentClientIsServedWhileFirstIsIdle) {
  Server s;
  int idle = connect_raw(s.srv->path());
  ASSERT_GE(idle, 0);
  send_all(idle, "{\"cmd\":");  // half a request, then silence
  json reply;
  std::string error;
  ASSERT_TRUE(control_request(s.srv->path(), json{{"cmd", "status"}}, reply, error, 2000)) << error;
  EXPECT_EQ(reply["ok"], true);
  send_all(idle, "\"late\"}\n");
  EXPECT_EQ(json::parse(read_line(idle))["echo"], "late");
  ::close(idle);
}

TEST(DaqControl, TooManyClientsAreRefusedWithAnError) {
  Server s;  // max 4 clients
  std::vector<int> fds;
  for (int i = 0; i < 4; ++i) {
    fds.push_back(connect_raw(s.srv->path()));
    send_all(fds.back(), "{\"cmd\":\"x\"}\n");
    EXPECT_EQ(json::parse(read_line(fds.back()))["ok"], true);
  }
  int extra = connect_raw(s.srv->path());
  ASSERT_GE(extra, 0);
  json r = json::parse(read_line(extra));
  EXPECT_EQ(r["error"], "too many clients");
  ::close(extra);
  for (int fd : fds) ::close(fd);
}

TEST(DaqControl, SocketModeIs0660) {
  Server s;
  struct stat st;
  ASSERT_EQ(::stat(s.srv->path().c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660u);
}

TEST(DaqControl, StaleSocketReplacedLiveSocketRefused) {
  Server s;
  std::string error;
  auto second = ControlServer::open(s.srv->path(), "", 4, [](const json&) { return json{}; }, error);
  EXPECT_FALSE(second);
  EXPECT_NE(error.find("another server"), std::string::npos) << error;

  // A stale socket file (no listener) is replaced.
  TempDir d;
  const auto p = d.path / "stale.sock";
  int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, p.c_str(), sizeof a.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ::close(fd);
  auto third = ControlServer::open(p, "", 4, [](const json&) { return json{{"ok", true}}; }, error);
  EXPECT_TRUE(third) << error;

  // A regular file at the path is never deleted.
  const auto f = d.path / "file";
  { std::FILE* x = std::fopen(f.c_str(), "w"); std::fclose(x); }
  EXPECT_FALSE(ControlServer::open(f, "", 4, [](const json&) { return json{}; }, error));
  EXPECT_TRUE(std::filesystem::exists(f));
}

TEST(DaqControl, UnknownGroupIsAStartError) {
  TempDir d;
  std::string error;
  EXPECT_FALSE(ControlServer::open(d.path / "s.sock", "no-such-group-xyz", 4, [](const json&) { return json{}; }, error));
  EXPECT_NE(error.find("control.group"), std::string::npos);
}
