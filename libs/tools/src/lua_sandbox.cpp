#include "spacemind/tools/lua_sandbox.hpp"

#include <lua5.4/lua.hpp>

#include <cstdlib>
#include <cstring>

namespace sm::tools {

namespace {

struct State {
  SandboxLimits limits;
  std::size_t used = 0, peak = 0;
  long long instructions = 0;
  std::chrono::steady_clock::time_point deadline;
  std::string output;
  bool output_truncated = false;
  const char* stopped_by = nullptr;  // which limit fired
};

void* limited_alloc(void* ud, void* ptr, size_t osize, size_t nsize) {
  auto* s = static_cast<State*>(ud);
  const size_t old = ptr ? osize : 0;
  if (nsize == 0) {
    std::free(ptr);
    s->used -= old;
    return nullptr;
  }
  if (nsize > old && s->used + (nsize - old) > s->limits.memory_bytes) {
    s->stopped_by = "memory limit";
    return nullptr;  // Lua raises "not enough memory"
  }
  void* p = std::realloc(ptr, nsize);
  if (p) {
    s->used = s->used - old + nsize;
    if (s->used > s->peak) s->peak = s->used;
  }
  return p;
}

State* state_of(lua_State* L) {
  void* ud = nullptr;
  lua_getallocf(L, &ud);
  return static_cast<State*>(ud);
}

void budget_hook(lua_State* L, lua_Debug*) {
  State* s = state_of(L);
  s->instructions += s->stopped_by ? 1 : 1000;
  const bool over_budget = s->instructions > s->limits.instructions;
  const bool over_time = std::chrono::steady_clock::now() > s->deadline;
  if (!over_budget && !over_time) return;
  if (!s->stopped_by) s->stopped_by = over_budget ? "instruction budget" : "wall-clock limit";
  // From now on this thread (main or coroutine) fails at every instruction, so a script that catches
  // the error with pcall or coroutine.resume is stopped at its first instruction outside them.
  lua_sethook(L, budget_hook, LUA_MASKCOUNT, 1);
  if (over_budget) luaL_error(L, "instruction budget exhausted (%lld instructions)", s->limits.instructions);
  luaL_error(L, "wall-clock limit of %d ms exceeded", static_cast<int>(s->limits.wall.count()));
}

int sandbox_print(lua_State* L) {
  State* s = state_of(L);
  const int n = lua_gettop(L);
  std::string line;
  for (int i = 1; i <= n; ++i) {
    size_t len = 0;
    const char* str = luaL_tolstring(L, i, &len);
    if (i > 1) line += '\t';
    line.append(str, len);
    lua_pop(L, 1);
  }
  line += '\n';
  if (s->output.size() + line.size() > s->limits.max_output_bytes) {
    s->output.append(line, 0, s->limits.max_output_bytes - std::min(s->output.size(), s->limits.max_output_bytes));
    s->output_truncated = true;
  } else {
    s->output += line;
  }
  return 0;
}

// load() restricted to text chunks: precompiled bytecode can break the VM's safety.
int sandbox_load(lua_State* L) {
  size_t len = 0;
  const char* chunk = luaL_checklstring(L, 1, &len);
  const char* name = luaL_optstring(L, 2, "=(load)");
  if (luaL_loadbufferx(L, chunk, len, name, "t") != LUA_OK) {
    lua_pushnil(L);
    lua_insert(L, -2);
    return 2;
  }
  return 1;
}

void open_safe_libs(lua_State* L) {
  static const luaL_Reg libs[] = {{LUA_GNAME, luaopen_base},       {LUA_STRLIBNAME, luaopen_string}, {LUA_TABLIBNAME, luaopen_table},
                                  {LUA_MATHLIBNAME, luaopen_math}, {LUA_UTF8LIBNAME, luaopen_utf8},  {LUA_COLIBNAME, luaopen_coroutine}};
  for (const auto& lib : libs) {
    luaL_requiref(L, lib.name, lib.func, 1);
    lua_pop(L, 1);
  }
  // Base functions that reach the file system or load bytecode.
  for (const char* name : {"dofile", "loadfile", "require", "collectgarbage"}) {
    lua_pushnil(L);
    lua_setglobal(L, name);
  }
  lua_pushcfunction(L, sandbox_print);
  lua_setglobal(L, "print");
  lua_pushcfunction(L, sandbox_load);
  lua_setglobal(L, "load");
  lua_getglobal(L, "string");
  lua_pushnil(L);
  lua_setfield(L, -2, "dump");
  lua_pop(L, 1);
  // math.random is fine (no I/O); seed it deterministically so runs repeat.
  lua_getglobal(L, "math");
  lua_getfield(L, -1, "randomseed");
  lua_pushinteger(L, 42);
  lua_call(L, 1, 0);
  lua_pop(L, 1);
}

}  // namespace

SandboxResult run_lua(const std::string& code, const SandboxLimits& limits) {
  SandboxResult r;
  State s;
  s.limits = limits;
  const auto t0 = std::chrono::steady_clock::now();
  s.deadline = t0 + limits.wall;
  lua_State* L = lua_newstate(limited_alloc, &s);
  if (!L) {
    r.error = "cannot create the Lua state";
    return r;
  }
  open_safe_libs(L);
  lua_sethook(L, budget_hook, LUA_MASKCOUNT, 1000);
  // The value of the last expression: try the last line as "return <line>", else run as written.
  int rc = LUA_ERRSYNTAX;
  std::string trimmed = code;
  while (!trimmed.empty() && (trimmed.back() == '\n' || trimmed.back() == ' ' || trimmed.back() == '\t' || trimmed.back() == ';'))
    trimmed.pop_back();
  const auto nl = trimmed.find_last_of('\n');
  const std::string head = nl == std::string::npos ? "" : trimmed.substr(0, nl + 1);
  const std::string last = nl == std::string::npos ? trimmed : trimmed.substr(nl + 1);
  if (!last.empty() && last.rfind("return", 0) != 0) {
    const std::string with_return = head + "return " + last;
    rc = luaL_loadbufferx(L, with_return.data(), with_return.size(), "=code", "t");
    if (rc != LUA_OK) lua_pop(L, 1);
  }
  if (rc != LUA_OK) rc = luaL_loadbufferx(L, code.data(), code.size(), "=code", "t");
  if (rc == LUA_OK) {
    const int base = lua_gettop(L) - 1;
    rc = lua_pcall(L, 0, LUA_MULTRET, 0);
    if (rc == LUA_OK) {
      const int n = lua_gettop(L) - base;
      for (int i = 1; i <= n; ++i) {
        size_t len = 0;
        const char* str = luaL_tolstring(L, base + i, &len);
        if (i > 1) r.value += '\t';
        r.value.append(str, len);
        lua_pop(L, 1);
      }
      r.ok = true;
    }
  }
  if (rc != LUA_OK) {
    const char* msg = lua_tostring(L, -1);
    r.error = msg ? msg : "error";
    if (s.stopped_by && std::strcmp(s.stopped_by, "memory limit") != 0)  // the limit, not what pcall made of it
      r.error = std::strcmp(s.stopped_by, "instruction budget") == 0
                    ? "instruction budget exhausted (" + std::to_string(limits.instructions) + " instructions)"
                    : "wall-clock limit of " + std::to_string(limits.wall.count()) + " ms exceeded";
    if (s.stopped_by && std::strcmp(s.stopped_by, "memory limit") == 0)
      r.error = "memory limit of " + std::to_string(limits.memory_bytes / (1024 * 1024)) + " MiB exceeded";
  }
  r.output = std::move(s.output);
  if (s.output_truncated) r.output += "\n[output truncated]";
  r.instructions = s.instructions;
  r.peak_memory = s.peak;
  lua_close(L);
  r.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace sm::tools
