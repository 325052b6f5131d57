#include "spacemind/redis/client.hpp"

#include <hiredis/hiredis.h>
#include <poll.h>
#include <sys/stat.h>

#include <cstdlib>
#include <fstream>

namespace sm::redis {

namespace {
Reply convert(const redisReply* r) {
  Reply out;
  switch (r->type) {
    case REDIS_REPLY_STRING: out.type = Reply::Type::String, out.str.assign(r->str, r->len); break;
    case REDIS_REPLY_STATUS: out.type = Reply::Type::Status, out.str.assign(r->str, r->len); break;
    case REDIS_REPLY_ERROR: out.type = Reply::Type::Error, out.str.assign(r->str, r->len); break;
    case REDIS_REPLY_INTEGER: out.type = Reply::Type::Integer, out.integer = r->integer; break;
    case REDIS_REPLY_ARRAY:
      out.type = Reply::Type::Array;
      for (size_t i = 0; i < r->elements; ++i) out.elements.push_back(convert(r->element[i]));
      break;
    default: out.type = Reply::Type::Nil;
  }
  return out;
}
}  // namespace

std::optional<std::string> read_password(const std::string& file, const std::string& env_var, std::string* error) {
  if (!file.empty() && !env_var.empty()) {
    if (error) *error = "give the Redis password as a file or as an environment variable, not both";
    return std::nullopt;
  }
  if (!env_var.empty()) {
    const char* v = std::getenv(env_var.c_str());
    if (!v || !*v) {
      if (error) *error = "the environment variable " + env_var + " (the Redis password) is not set";
      return std::nullopt;
    }
    return std::string(v);
  }
  if (file.empty()) return std::string();
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) {
    if (error) *error = "cannot read the Redis password file " + file;
    return std::nullopt;
  }
  if (st.st_mode & (S_IRWXG | S_IRWXO)) {
    if (error) *error = "the Redis password file " + file + " is readable by others (chmod 600 " + file + ")";
    return std::nullopt;
  }
  std::ifstream in(file);
  std::string line;
  if (!in || !std::getline(in, line) || line.empty()) {
    if (error) *error = "the Redis password file " + file + " is empty or unreadable";
    return std::nullopt;
  }
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

Client::~Client() { close(); }

void Client::close() {
  if (ctx_) redisFree(ctx_);
  ctx_ = nullptr;
}

bool Client::connect(const Options& o, std::string* error) {
  close();
  timeval tv{static_cast<long>(o.timeout_s), static_cast<long>((o.timeout_s - static_cast<long>(o.timeout_s)) * 1e6)};
  ctx_ = redisConnectWithTimeout(o.host.c_str(), o.port, tv);
  if (!ctx_ || ctx_->err) {
    if (error) *error = ctx_ ? ctx_->errstr : "out of memory";
    close();
    return false;
  }
  redisSetTimeout(ctx_, tv);
  redisEnableKeepAlive(ctx_);
  auto check = [&](std::vector<std::string_view> args, const char* what) {
    auto r = command(args, error);
    if (!r) return false;
    if (r->type == Reply::Type::Error) {
      if (error) *error = std::string(what) + " failed: " + r->str;
      close();
      return false;
    }
    return true;
  };
  if (!o.password.empty() && !check({"AUTH", o.password}, "AUTH")) return false;
  if (o.db != 0 && !check({"SELECT", std::to_string(o.db)}, "SELECT")) return false;
  return true;
}

std::optional<Reply> Client::command(const std::vector<std::string_view>& args, std::string* error) {
  if (!ctx_) {
    if (error) *error = "not connected";
    return std::nullopt;
  }
  std::vector<const char*> argv;
  std::vector<size_t> lens;
  for (auto a : args) argv.push_back(a.data()), lens.push_back(a.size());
  auto* r = static_cast<redisReply*>(redisCommandArgv(ctx_, static_cast<int>(argv.size()), argv.data(), lens.data()));
  if (!r) {
    if (error) *error = ctx_->errstr[0] ? ctx_->errstr : "connection lost";
    close();
    return std::nullopt;
  }
  Reply out = convert(r);
  freeReplyObject(r);
  return out;
}

bool Client::subscribe(const std::vector<std::string>& channels, std::string* error) {
  std::vector<std::string_view> args{"SUBSCRIBE"};
  for (const auto& c : channels) args.push_back(c);
  std::vector<const char*> argv;
  std::vector<size_t> lens;
  for (auto a : args) argv.push_back(a.data()), lens.push_back(a.size());
  if (!ctx_ || redisAppendCommandArgv(ctx_, static_cast<int>(argv.size()), argv.data(), lens.data()) != REDIS_OK) {
    if (error) *error = "cannot send SUBSCRIBE";
    close();
    return false;
  }
  for (size_t i = 0; i < channels.size(); ++i) {  // one confirmation per channel
    void* r = nullptr;
    if (redisGetReply(ctx_, &r) != REDIS_OK || !r) {
      if (error) *error = ctx_->errstr;
      close();
      return false;
    }
    freeReplyObject(r);
  }
  return true;
}

bool Client::read_messages(std::vector<Message>* out, int timeout_ms, std::string* error) {
  if (!ctx_) {
    if (error) *error = "not connected";
    return false;
  }
  auto drain = [&]() -> bool {
    for (;;) {
      void* r = nullptr;
      if (redisGetReplyFromReader(ctx_, &r) != REDIS_OK) {
        if (error) *error = ctx_->errstr;
        close();
        return false;
      }
      if (!r) return true;
      auto* rep = static_cast<redisReply*>(r);
      if (rep->type == REDIS_REPLY_ARRAY && rep->elements == 3 && rep->element[0]->type == REDIS_REPLY_STRING &&
          std::string_view(rep->element[0]->str, rep->element[0]->len) == "message")
        out->push_back(
            Message{std::string(rep->element[1]->str, rep->element[1]->len), std::string(rep->element[2]->str, rep->element[2]->len)});
      freeReplyObject(rep);
    }
  };
  if (!drain()) return false;  // replies already buffered
  pollfd p{ctx_->fd, POLLIN, 0};
  int n = ::poll(&p, 1, timeout_ms);
  if (n < 0) return true;  // EINTR
  if (n == 0) return true;
  if (redisBufferRead(ctx_) != REDIS_OK) {
    if (error) *error = ctx_->errstr[0] ? ctx_->errstr : "connection closed";
    close();
    return false;
  }
  return drain();
}

}  // namespace sm::redis
