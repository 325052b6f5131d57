// A small hiredis wrapper shared by gateway_redis and the simulator: binary-safe argv commands
// (redisCommandArgv: a 1 MiB SET costs ~0.4 ms instead of ~8 ms with format strings), AUTH and
// SELECT on connect, and a pub/sub reader that waits with poll() so it can time out without
// breaking the connection (a hiredis read timeout leaves the context unusable).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

struct redisContext;

namespace sm::redis {

struct Options {
  std::string host = "127.0.0.1";
  int port = 6379;
  int db = 0;
  std::string password;
  double timeout_s = 2.0;
};

// A Redis password from a file (its first line; the file must not be readable by group or others,
// as ssh insists for keys) or from an environment variable: never from a command line, where `ps`
// and the logs would show it. Both empty: no password (""). nullopt and *error (naming the file or
// variable, never the secret) when the one named cannot be read.
std::optional<std::string> read_password(const std::string& file, const std::string& env_var, std::string* error);

struct Reply {
  enum class Type { Nil, String, Integer, Array, Status, Error } type = Type::Nil;
  long long integer = 0;
  std::string str;
  std::vector<Reply> elements;
};

struct Message {
  std::string channel;
  std::string payload;
};

class Client {
 public:
  Client() = default;
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  bool connect(const Options& options, std::string* error);
  bool connected() const { return ctx_ != nullptr; }
  void close();

  // nullopt on a connection error (the client is then closed, *error says why). A Redis error
  // reply is returned as Reply::Type::Error.
  std::optional<Reply> command(const std::vector<std::string_view>& args, std::string* error);

  // Switches the connection to subscriber mode.
  bool subscribe(const std::vector<std::string>& channels, std::string* error);
  // Waits up to timeout_ms for messages and appends them. False on a connection error.
  bool read_messages(std::vector<Message>* out, int timeout_ms, std::string* error);

 private:
  redisContext* ctx_ = nullptr;
};

}  // namespace sm::redis
