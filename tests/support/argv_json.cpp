// Test helper: writes its arguments after the first (argv[2..]) as a JSON array of strings into
// the file argv[1], then waits for a signal. The launcher's exec services run it to show what
// reached the program, element by element. No shell, no libraries beyond the C++ standard one.
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <string>

int main(int argc, char** argv) {
  if (argc < 2) return 64;
  std::string out = "[";
  for (int i = 2; i < argc; ++i) {
    out += i > 2 ? ",\"" : "\"";
    for (const char* p = argv[i]; *p; ++p) {
      const auto c = static_cast<unsigned char>(*p);
      if (c == '"' || c == '\\')
        out += '\\', out += static_cast<char>(c);
      else if (c < 0x20) {
        char b[8];
        std::snprintf(b, sizeof b, "\\u%04x", c);
        out += b;
      } else
        out += static_cast<char>(c);
    }
    out += '"';
  }
  out += "]\n";
  const std::string tmp = std::string(argv[1]) + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "w");
  if (!f) return 1;
  std::fwrite(out.data(), 1, out.size(), f);
  std::fclose(f);
  std::rename(tmp.c_str(), argv[1]);
  ::pause();  // a service runs until the launcher stops it
  return 0;
}
