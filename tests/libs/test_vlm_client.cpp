// The VLM client against local HTTP servers that misbehave: rate limits, server errors, slow
// replies, refused and reset connections, broken bodies, tool calls in the wrong place, invalid
// arguments. Real HTTP on loopback throughout.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "scripted_model.hpp"
#include "spacemind/vlm/client.hpp"
#include "spacemind/vlm/json_text.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using sm::test::completion;
using sm::test::ScriptedModel;
using sm::test::ScriptedReply;
using namespace sm::vlm;

namespace {

json nav_tools() {
  const json num = {{"type", "number"}};
  return json::array(
      {sm::test::openai_tool("set_position", "move", sm::test::object_schema({{"dx", num}, {"dy", num}, {"dz", num}})),
       sm::test::openai_tool("terminate_navigation", "stop", sm::test::object_schema({{"reason", {{"type", "string"}}}}, false))});
}

ModelConfig config_for(const std::string& base_url) {
  ModelConfig c;
  c.alias = "test";
  c.base_url = base_url;
  c.model = "test-model";
  c.timeout_s = 5;
  c.connect_timeout_s = 1;
  c.max_attempts = 3;
  return c;
}

struct Waits {
  std::vector<double> s;
  void attach(Client& c) {
    c.sleeper = [this](double v) { s.push_back(v); };
  }
};

ChatRequest decision();

// One decision asked of a client of `c`, the back-off waits it took recorded (not slept).
struct Asked {
  ChatResponse r;
  std::vector<double> waits;
};
// A reply that came, after `attempts` tries, with this content.
void expect_answer(const ChatResponse& r, int attempts, const std::string& content) {
  EXPECT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.attempts, attempts);
  EXPECT_EQ(r.content, content);
}

Asked ask_once(const ModelConfig& c) {
  Client client(c);
  Waits w;
  w.attach(client);
  Asked a{client.chat(decision()), {}};
  a.waits = w.s;
  return a;
}

ChatRequest decision() {
  ChatRequest r;
  r.call_type = "decision";
  r.system = "You fly.";
  r.text = {"Mission: approach."};
  r.tools = nav_tools();
  return r;
}

std::pair<int, int> png_size(const std::string& png) {
  auto be32 = [&](std::size_t o) {
    return (static_cast<unsigned char>(png[o]) << 24) | (static_cast<unsigned char>(png[o + 1]) << 16) |
           (static_cast<unsigned char>(png[o + 2]) << 8) | static_cast<unsigned char>(png[o + 3]);
  };
  return {be32(16), be32(20)};
}

// A TCP server that resets the first `resets` connections and answers the rest with `body`.
class ResettingServer {
 public:
  ResettingServer(int resets, std::string body) : resets_(resets), body_(std::move(body)) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    ::listen(fd_, 8);
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { run(); });
  }
  ~ResettingServer() {
    stop_ = true;
    ::shutdown(fd_, SHUT_RDWR);
    ::close(fd_);
    thread_.join();
  }
  int port() const { return port_; }
  int connections() const { return connections_; }

 private:
  void run() {
    while (!stop_) {
      int c = ::accept(fd_, nullptr, nullptr);
      if (c < 0) return;
      ++connections_;
      std::string req;
      char buf[4096];
      // read the head and the body (Content-Length)
      while (req.find("\r\n\r\n") == std::string::npos) {
        ssize_t n = ::read(c, buf, sizeof buf);
        if (n <= 0) break;
        req.append(buf, n);
      }
      if (resets_ > 0) {
        --resets_;
        linger l{1, 0};  // close with RST
        ::setsockopt(c, SOL_SOCKET, SO_LINGER, &l, sizeof l);
        ::close(c);
        continue;
      }
      auto p = req.find("Content-Length: ");
      std::size_t want = p == std::string::npos ? 0 : std::stoul(req.substr(p + 16));
      std::size_t have = req.size() - req.find("\r\n\r\n") - 4;
      while (have < want) {
        ssize_t n = ::read(c, buf, sizeof buf);
        if (n <= 0) break;
        have += n;
      }
      std::string resp =
          "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: " + std::to_string(body_.size()) +
          "\r\n\r\n" + body_;
      ssize_t w = ::write(c, resp.data(), resp.size());
      (void)w;
      ::close(c);
    }
  }
  int fd_ = -1, port_ = 0;
  std::atomic<int> resets_;
  std::atomic<int> connections_{0};
  std::string body_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// A minimal valid PNG (w x h, 8-bit grey).
std::string tiny_png(int w, int h) {
  // a minimal valid PNG built by hand: 8-bit grey, no filter, stored (uncompressed) deflate
  auto crc = [](const std::string& s) {
    unsigned c = 0xffffffffu;
    for (unsigned char ch : s) {
      c ^= ch;
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return c ^ 0xffffffffu;
  };
  auto be = [](unsigned v) { return std::string{char(v >> 24), char(v >> 16), char(v >> 8), char(v)}; };
  auto chunk = [&](const std::string& type, const std::string& data) { return be(data.size()) + type + data + be(crc(type + data)); };
  std::string raw;
  for (int y = 0; y < h; ++y) {
    raw += '\0';
    raw += std::string(w, char(40 + y % 100));
  }
  // zlib stream with stored blocks
  std::string z = "\x78\x01";
  for (std::size_t off = 0; off < raw.size();) {
    std::size_t n = std::min<std::size_t>(65535, raw.size() - off);
    bool last = off + n == raw.size();
    z += char(last ? 1 : 0);
    z += char(n & 0xff);
    z += char(n >> 8);
    z += char(~n & 0xff);
    z += char((~n >> 8) & 0xff);
    z += raw.substr(off, n);
    off += n;
  }
  unsigned a = 1, b = 0;
  for (unsigned char ch : raw) {
    a = (a + ch) % 65521;
    b = (b + a) % 65521;
  }
  z += be((b << 16) | a);
  std::string ihdr = be(w) + be(h) + std::string("\x08\x00\x00\x00\x00", 5);
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", z) + chunk("IEND", "");
}

}  // namespace

// ---------------------------------------------------------------- configuration

TEST(ModelConfig, EveryShippedModelLoadsAndBuildsARequest) {
  auto aliases = model_aliases(default_models_file());
  for (const char* needed : {"standin", "vllm-qwen3-vl-8b", "ollama-qwen2.5vl", "llamacpp-qwen2.5vl"})
    EXPECT_NE(std::find(aliases.begin(), aliases.end(), needed), aliases.end()) << needed;
  for (const auto& a : aliases) {
    ModelConfig c = load_model_config(default_models_file(), a);
    Client client(c);
    ChatRequest r = decision();
    r.images = {{tiny_png(8, 8), ""}};
    r.response_schema = {{"type", "object"}};
    r.schema_name = "x";
    json body = client.request_body(r);
    EXPECT_EQ(body["model"], c.model) << a;
    EXPECT_EQ(body["messages"][0]["role"], "system");
    EXPECT_EQ(body["messages"][1]["content"][1]["image_url"]["url"].get<std::string>().rfind("data:image/png;base64,", 0), 0u);
    EXPECT_EQ(body["tools"].size(), 2u);
    EXPECT_EQ(body["tool_choice"], "auto");
    EXPECT_EQ(body.contains("response_format"), c.supports_response_format) << a;
  }
}

TEST(ModelConfig, ErrorsNameTheFileAliasAndField) {
  auto expect_error = [](const std::string& text, const std::string& alias, const std::string& needle) {
    std::string f = sm::test::write_temp_file("models.json", text);
    try {
      load_model_config(f, alias);
      ADD_FAILURE() << "no error for " << text;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
    }
  };
  expect_error(R"({"models":{"a":{"base_url":"http://x/v1","model":"m","temprature":0.1}}})", "a", "unknown field \"temprature\"");
  expect_error(R"({"models":{"a":{"model":"m"}}})", "a", "missing \"base_url\"");
  expect_error(R"({"models":{"a":{"base_url":"ftp://x","model":"m"}}})", "a", "base_url must start with http");
  expect_error(R"({"models":{"a":{"base_url":"http://x/v1","model":"m","top_p":3}}})", "a", "top_p must be a number in [0, 1]");
  expect_error(R"({"models":{"a":{"base_url":"http://x/v1","model":"m"}}})", "b", "no model \"b\" (known: a)");
  expect_error(R"([1,2])", "a", "not a JSON object");
}

// ---------------------------------------------------------------- request content

TEST(VlmClient, ImagesGoAsDataUrlsWithTheirMimeTypeAndAreDownscaled) {
  EXPECT_EQ(detect_mime(tiny_png(4, 4)), "image/png");
  EXPECT_EQ(detect_mime(std::string("\xFF\xD8\xFF\xE0rest", 8)), "image/jpeg");
  EXPECT_EQ(detect_mime("GIF89a...."), "image/gif");
  EXPECT_EQ(detect_mime("hello"), "");
  ScriptedModel server;
  server.push_ok(completion("ok"));
  ModelConfig c = config_for(server.base_url());
  c.max_image_side = 64;
  Client client(c);
  ChatRequest r;
  r.text = {"memory", "task"};
  r.images = {{tiny_png(200, 100), ""}, {std::string("\xFF\xD8\xFF\xE0jpegdata", 12), ""}};
  ASSERT_TRUE(client.chat(r).ok);
  json content = server.request(0)["messages"][0]["content"];  // no system message given
  ASSERT_EQ(content.size(), 4u);
  EXPECT_EQ(content[0]["text"], "memory");
  EXPECT_EQ(content[1]["text"], "task");
  std::string url = content[2]["image_url"]["url"];
  ASSERT_EQ(url.rfind("data:image/png;base64,", 0), 0u);
  // decode the base64 PNG and read its size from IHDR: 200x100 fitted into 64 -> 64x32
  std::string b64 = url.substr(url.find(',') + 1), png;
  {
    const std::string tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    unsigned v = 0;
    int bits = 0;
    for (char ch : b64) {
      auto p = tbl.find(ch);
      if (p == std::string::npos) continue;
      v = (v << 6) | p;
      bits += 6;
      if (bits >= 8) png += char((v >> (bits -= 8)) & 0xff);
    }
  }
  EXPECT_EQ(png_size(png), std::make_pair(64, 32));
  // the JPEG could not be decoded (it is not a real JPEG) so it is sent as it is, labelled as JPEG
  EXPECT_EQ(content[3]["image_url"]["url"].get<std::string>().rfind("data:image/jpeg;base64,", 0), 0u);
}

TEST(VlmClient, SendsToolsToolChoiceAndResponseFormatOnlyWhereSupported) {
  ScriptedModel server;
  server.push_ok(completion("{}"));
  server.push_ok(completion("{}"));
  ModelConfig c = config_for(server.base_url());
  c.extra_body = {{"chat_template_kwargs", {{"enable_thinking", false}}}};
  Client client(c);
  ChatRequest r = decision();
  r.tool_choice = "required";
  r.schema_name = "skill_route";
  r.response_schema = {{"type", "object"}, {"properties", {{"a", {{"type", "string"}}}}}};
  ASSERT_TRUE(client.chat(r).ok);
  json b = server.request(0);
  EXPECT_EQ(b["tools"], nav_tools());
  EXPECT_EQ(b["tool_choice"], "required");
  EXPECT_EQ(b["response_format"]["type"], "json_schema");
  EXPECT_EQ(b["response_format"]["json_schema"]["name"], "skill_route");
  EXPECT_EQ(b["chat_template_kwargs"]["enable_thinking"], false);
  EXPECT_EQ(b["max_tokens"], c.max_tokens);
  c.supports_response_format = false;
  Client plain(c);
  ASSERT_TRUE(plain.chat(r).ok);
  EXPECT_FALSE(server.request(1).contains("response_format"));
}

TEST(VlmClient, ApiKeyComesFromTheNamedVariableAndIsNeverTraced) {
  ScriptedModel server;
  server.push({401, R"({"error":"bad key"})", {}, 0});
  server.push_ok(completion("fine"));
  ::setenv("SM_TEST_VLM_KEY", "sk-very-secret-123", 1);
  ModelConfig c = config_for(server.base_url());
  c.api_key_env = "SM_TEST_VLM_KEY";
  std::string dir = sm::test::write_temp_file("trace-key/.keep", "");
  dir = fs::path(dir).parent_path().string();
  auto trace = std::make_shared<TraceWriter>(dir);
  Client client(c, trace);
  ChatResponse first = client.chat(decision());
  EXPECT_FALSE(first.ok);
  EXPECT_EQ(first.attempts, 1) << "401 is not retried";
  EXPECT_NE(first.error.find("HTTP 401"), std::string::npos);
  EXPECT_EQ(first.error.find("sk-very-secret"), std::string::npos);
  ASSERT_TRUE(client.chat(decision()).ok);
  EXPECT_EQ(server.authorization(0), "Bearer sk-very-secret-123");
  std::ifstream in(trace->file());
  std::string all((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(all.find("sk-very-secret"), std::string::npos);
  EXPECT_NE(all.find("HTTP 401"), std::string::npos);
  ::unsetenv("SM_TEST_VLM_KEY");
}

// ---------------------------------------------------------------- retries

TEST(VlmClient, RetriesA429AfterItsRetryAfterSeconds) {
  ScriptedModel server;
  server.push({429, R"({"error":"slow down"})", {{"Retry-After", "2"}}, 0});
  server.push({429, R"({"error":"slow down"})", {{"Retry-After", "999"}}, 0});
  server.push_ok(completion("ok now"));
  ModelConfig c = config_for(server.base_url());
  c.retry_after_max_s = 5;
  const auto [r, waits] = ask_once(c);
  expect_answer(r, 3, "ok now");
  ASSERT_EQ(waits.size(), 2u);
  EXPECT_DOUBLE_EQ(waits[0], 2.0);
  EXPECT_DOUBLE_EQ(waits[1], 5.0) << "a huge Retry-After is capped";
}

TEST(VlmClient, Retries5xxWithJitteredExponentialBackoffThenGivesUp) {
  ScriptedModel server;
  server.set_fallback({503, R"({"error":"down"})", {}, 0});
  ModelConfig c = config_for(server.base_url());
  c.max_attempts = 4;
  c.backoff_initial_s = 1;
  c.backoff_max_s = 3;
  const auto [r, waits] = ask_once(c);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.attempts, 4);
  EXPECT_EQ(server.requests(), 4u);
  EXPECT_NE(r.error.find("HTTP 503"), std::string::npos);
  ASSERT_EQ(waits.size(), 3u);
  const double cap[] = {1, 2, 3};
  for (int i = 0; i < 3; ++i) {
    EXPECT_GE(waits[i], cap[i] * 0.5) << i;
    EXPECT_LE(waits[i], cap[i]) << i;
  }
}

TEST(VlmClient, A400IsNotRetried) {
  ScriptedModel server;
  server.set_fallback({400, R"({"error":"bad request"})", {}, 0});
  Client client(config_for(server.base_url()));
  ChatResponse r = client.chat(decision());
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.attempts, 1);
  EXPECT_EQ(r.http_status, 400);
}

TEST(VlmClient, ASlowServerHitsTheTotalTimeoutAndIsRetried) {
  ScriptedModel server;
  server.push({200, completion("late"), {}, 3.0});
  server.push_ok(completion("in time"));
  ModelConfig c = config_for(server.base_url());
  c.timeout_s = 0.4;
  Client client(c);
  Waits w;
  w.attach(client);
  auto t0 = std::chrono::steady_clock::now();
  ChatResponse r = client.chat(decision());
  double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  expect_answer(r, 2, "in time");
  EXPECT_LT(took, 2.5) << "the first attempt was cut at the timeout, not waited out";
}

TEST(VlmClient, ARefusedConnectionIsRetriedAndReported) {
  int port = sm::test::free_loopback_port();  // nothing listens there
  ModelConfig c = config_for("http://127.0.0.1:" + std::to_string(port) + "/v1");
  const auto [r, waits] = ask_once(c);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.attempts, 3);
  EXPECT_NE(r.error.find("transport"), std::string::npos) << r.error;
}

TEST(VlmClient, AResetConnectionIsRetried) {
  ResettingServer server(1, completion("after reset"));
  Client client(config_for("http://127.0.0.1:" + std::to_string(server.port()) + "/v1"));
  Waits w;
  w.attach(client);
  ChatResponse r = client.chat(decision());
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.attempts, 2);
  EXPECT_EQ(server.connections(), 2);
  EXPECT_EQ(r.content, "after reset");
}

TEST(VlmClient, BrokenOrEmptyBodiesAreRetried) {
  ScriptedModel server;
  server.push_ok("this is not json");
  server.push_ok(R"({"choices":[]})");
  server.push_ok(completion(" "));
  server.push_ok(completion("finally"));
  ModelConfig c = config_for(server.base_url());
  c.max_attempts = 4;
  const auto [r, waits] = ask_once(c);
  expect_answer(r, 4, "finally");
}

// ---------------------------------------------------------------- tool calls

TEST(VlmClient, TakesToolCallsFromToolCalls) {
  ScriptedModel server;
  server.push_ok(completion("moving", {{"set_position", R"({"dx": 1.5, "dy": 0, "dz": -0.5})"}}));
  Client client(config_for(server.base_url()));
  ChatResponse r = client.decide(decision());
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(r.tool_calls.size(), 1u);
  EXPECT_FALSE(r.tool_calls_from_content);
  EXPECT_EQ(r.tool_calls[0].name, "set_position");
  EXPECT_EQ(r.tool_calls[0].problem, "");
  EXPECT_DOUBLE_EQ(r.tool_calls[0].arguments["dz"].get<double>(), -0.5);
  EXPECT_EQ(r.prompt_tokens, 11u);
}

TEST(VlmClient, RecoversToolCallsLeftInTheContent) {
  const std::vector<std::string> contents = {
      "I will approach.\n<tool_call>\n{\"name\": \"set_position\", \"arguments\": {\"dx\": 2, \"dy\": 0, \"dz\": 0}}\n</tool_call>",
      "Plan:\n```json\n{\"name\": \"set_position\", \"arguments\": {\"dx\": 2, \"dy\": 0, \"dz\": 0}}\n```",
      "{\"name\": \"set_position\", \"arguments\": \"{\\\"dx\\\": 2, \\\"dy\\\": 0, \\\"dz\\\": 0}\"}",
      "Calling {\"function\": {\"name\": \"set_position\", \"arguments\": {\"dx\": 2, \"dy\": 0, \"dz\": 0}}} now",
  };
  for (const auto& content : contents) {
    ScriptedModel server;
    server.push_ok(completion(content));
    Client client(config_for(server.base_url()));
    ChatResponse r = client.decide(decision());
    ASSERT_TRUE(r.ok) << content << ": " << r.error;
    ASSERT_EQ(r.tool_calls.size(), 1u) << content;
    EXPECT_TRUE(r.tool_calls_from_content);
    EXPECT_EQ(r.tool_calls[0].name, "set_position");
    EXPECT_EQ(r.tool_calls[0].problem, "") << content;
    EXPECT_DOUBLE_EQ(r.tool_calls[0].arguments["dx"].get<double>(), 2.0);
  }
}

TEST(VlmClient, RepairsArgumentsWhereSafe) {
  ScriptedModel server;
  server.push_ok(completion("", {{"set_position", R"({"dx": +1.5, "dy": '0', "dz": "-0.25",})"}}));
  Client client(config_for(server.base_url()));
  ChatResponse r = client.decide(decision());
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(r.tool_calls.size(), 1u);
  EXPECT_EQ(r.tool_calls[0].problem, "");
  EXPECT_DOUBLE_EQ(r.tool_calls[0].arguments["dx"].get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(r.tool_calls[0].arguments["dy"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(r.tool_calls[0].arguments["dz"].get<double>(), -0.25);
  EXPECT_EQ(server.requests(), 1u) << "no round-trip needed";
}

TEST(VlmClient, OneRepairRoundTripTellsTheModelWhatWasWrong) {
  ScriptedModel server;
  server.push_ok(completion("go", {{"move_forward", R"({"m": 2})"}}));
  server.push_ok(completion("sorry", {{"set_position", R"({"dx": 2, "dy": 0, "dz": 0})"}}));
  Client client(config_for(server.base_url()));
  ChatResponse r = client.decide(decision());
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_TRUE(r.repaired);
  EXPECT_EQ(r.tool_calls[0].name, "set_position");
  ASSERT_EQ(server.requests(), 2u);
  json msgs = server.request(1)["messages"];
  ASSERT_EQ(msgs.size(), 4u);
  EXPECT_EQ(msgs[2]["role"], "assistant");
  EXPECT_NE(msgs[2]["content"].get<std::string>().find("move_forward"), std::string::npos);
  EXPECT_NE(msgs[3]["content"].get<std::string>().find("unknown tool 'move_forward'"), std::string::npos);
  EXPECT_NE(msgs[3]["content"].get<std::string>().find("set_position"), std::string::npos);
}

TEST(VlmClient, GivesUpAfterOneFailedRepair) {
  ScriptedModel server;
  server.push_ok(completion("", {{"set_position", R"({"dx": "far", "dy": 0, "dz": 0})"}}));
  server.push_ok(completion("", {{"set_position", R"({"dx": 1, "dy"})"}}));
  Client client(config_for(server.base_url()));
  ChatResponse r = client.decide(decision());
  EXPECT_FALSE(r.ok);
  EXPECT_TRUE(r.repaired);
  EXPECT_NE(r.error.find("after one repair"), std::string::npos) << r.error;
  EXPECT_NE(server.request(1)["messages"][3]["content"].get<std::string>().find("'dx' must be a finite number"), std::string::npos)
      << server.request(1)["messages"][3]["content"];
  EXPECT_EQ(server.requests(), 2u);
}

// ---------------------------------------------------------------- trace

TEST(VlmClient, TracesOneLinePerCallWithImagesStoredOnce) {
  ScriptedModel server;
  server.push_ok(completion("a", {{"set_position", R"({"dx": 1, "dy": 0, "dz": 0})"}}));
  server.push_ok(completion("b"));
  std::string dir = fs::path(sm::test::write_temp_file("trace-img/.keep", "")).parent_path().string();
  auto trace = std::make_shared<TraceWriter>(dir);
  Client client(config_for(server.base_url()), trace);
  ChatRequest r = decision();
  const std::string png = tiny_png(16, 16);
  r.images = {{png, ""}};
  r.metadata = {{"episode_id", "ep-1"}, {"step", 3}};
  ASSERT_TRUE(client.chat(r).ok);
  ASSERT_TRUE(client.chat(r).ok);
  std::ifstream in(trace->file());
  std::vector<json> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(json::parse(l));
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0]["call_type"], "decision");
  EXPECT_EQ(lines[0]["episode_id"], "ep-1");
  EXPECT_EQ(lines[0]["response"]["tool_calls"][0]["name"], "set_position");
  EXPECT_EQ(lines[1]["response"]["content"], "b");
  std::string path = lines[0]["request"]["messages"][1]["content"][1]["path"];
  EXPECT_EQ(path, lines[1]["request"]["messages"][1]["content"][1]["path"]);
  std::ifstream img(fs::path(dir) / path, std::ios::binary);
  std::string stored((std::istreambuf_iterator<char>(img)), {});
  EXPECT_EQ(stored, png);
  int files = 0;
  for (auto& e : fs::directory_iterator(fs::path(dir) / "images")) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  std::ifstream all_in(trace->file());
  std::string all((std::istreambuf_iterator<char>(all_in)), {});
  EXPECT_EQ(all.find("base64"), std::string::npos) << "images are referenced, not inlined";
}

// ---------------------------------------------------------------- JSON in text

TEST(JsonText, RepairsOnlyOutsideStrings) {
  EXPECT_EQ(*parse_lenient(R"({"a": +1, "b": [1, 2,], "c": 'x', "d": True, "e": None,})"),
            json::parse(R"({"a":1,"b":[1,2],"c":"x","d":true,"e":null})"));
  EXPECT_EQ(*parse_lenient(R"({"s": "keep +1, and ,] and True"})"), json::parse(R"({"s": "keep +1, and ,] and True"})"));
  EXPECT_EQ(*parse_lenient(R"({'q': 'it"s'})"), json::parse(R"({"q": "it\"s"})"));
  EXPECT_FALSE(parse_lenient("{\"a\": "));
}

// Found by fuzzing (fuzz/regressions/tool_calls/deeply-nested-arguments): a reply whose tool-call
// arguments nested 150000 arrays ended the agent on a stack overflow (json values copy and print
// themselves recursively). Text nested deeper than kMaxJsonDepth is now refused unparsed.
TEST(JsonText, RefusesJsonNestedDeeperThanTheBound) {
  const auto nested = [](int n) { return std::string(n, '[') + std::string(n, ']'); };
  EXPECT_TRUE(parse_lenient(nested(kMaxJsonDepth)));
  EXPECT_FALSE(parse_lenient(nested(kMaxJsonDepth + 1)));
  EXPECT_FALSE(parse_lenient(nested(150000)));
  EXPECT_TRUE(parse_lenient("{\"s\": \"" + std::string(1000, '[') + "\"}")) << "brackets inside strings do not nest";
  ToolCall call;
  call.name = "set_position";
  call.raw_arguments = "{\"dx\": " + nested(150000) + "}";
  const json tools = json::parse(R"([{"type": "function", "function": {"name": "set_position", "parameters": {"type": "object"}}}])");
  check_tool_call(call, tools);
  EXPECT_NE(call.problem.find("are not a JSON object"), std::string::npos) << call.problem.substr(0, 200);
  EXPECT_TRUE(call.arguments.is_null());
  // the same text as a reply's content: nothing usable is recovered, and nothing breaks
  for (auto& c : tool_calls_from_content("{\"name\": \"set_position\", \"arguments\": " + nested(150000) + "}")) check_tool_call(c, tools);
}

TEST(JsonText, FindsTheObjectInFencesTagsAndProse) {
  EXPECT_EQ((*extract_json_object("```json\n{\"a\": 1}\n```"))["a"], 1);
  EXPECT_EQ((*extract_json_object("Sure! {\"a\": {\"b\": \"}\"}} hope that helps"))["a"]["b"], "}");
  EXPECT_EQ((*extract_json_object("<tool_call>{\"name\": \"x\"}</tool_call>"))["name"], "x");
  EXPECT_FALSE(extract_json_object("no json here"));
  EXPECT_FALSE(extract_json_object("[1, 2]"));
}
