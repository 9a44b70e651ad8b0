// Standalone driver for a libFuzzer target where there is no libFuzzer (g++): runs every file of
// the seed corpus, then deterministic random mutations of them (libFuzzer-like: bit flips, byte
// edits, inserted tokens of the format, duplicated and spliced lines), so ctest replays the
// corpus and some distance around it on every build. The real fuzzer: tools/fuzz.sh.
//   fuzz_driver CORPUS_DIR_OR_FILE... [--mutations N] [--seed S] [--dict FILE]
// --dict: the tokens to insert, from a libFuzzer dictionary (the target's own, as tools/fuzz.sh
// gives it to libFuzzer); without it the candump -L tokens below.
// An input that aborts (a broken invariant, a sanitizer report) is written to
// fuzz-crash-<pid>.bin in $FUZZ_CRASH_DIR (default: the working directory) and its path printed,
// so that it can be replayed and kept in the corpus.
#include <algorithm>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <fcntl.h>
#include <unistd.h>
// The death callback where the runtime is linked (ASan): the header alone is no sign of it.
#if defined(__SANITIZE_ADDRESS__)
#define EXC_FUZZ_HAVE_DEATH_CALLBACK 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define EXC_FUZZ_HAVE_DEATH_CALLBACK 1
#endif
#endif
#ifdef EXC_FUZZ_HAVE_DEATH_CALLBACK
#include <sanitizer/common_interface_defs.h>
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);
// Optional, as in libFuzzer: the target's start-up, before the first input.
extern "C" __attribute__((weak)) int LLVMFuzzerInitialize(int* argc, char*** argv);

// Sanitizer reports end in abort() (GCC's runtimes do not call the death callback), so that the
// SIGABRT handler below saves the input; stack traces for UBSan too. The environment's
// ASAN_OPTIONS / UBSAN_OPTIONS still override these.
extern "C" const char* __asan_default_options() { return "abort_on_error=1"; }
extern "C" const char* __ubsan_default_options() { return "abort_on_error=1:print_stacktrace=1"; }

namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), {});
}

// The input being run, for the crash file (written from a signal handler: plain syscalls).
const Bytes* g_current = nullptr;
char g_crash_path[4096];

void save_crash() {
  static volatile std::sig_atomic_t saved = 0;
  if (saved || g_current == nullptr) return;
  saved = 1;
  const int fd = open(g_crash_path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return;
  std::size_t done = 0;
  while (done < g_current->size()) {
    const ssize_t n = write(fd, g_current->data() + done, g_current->size() - done);
    if (n <= 0) break;
    done += static_cast<std::size_t>(n);
  }
  close(fd);
  const char msg[] = "fuzz driver: the input is in ";
  (void)!write(2, msg, sizeof msg - 1);
  (void)!write(2, g_crash_path, std::strlen(g_crash_path));
  (void)!write(2, "\n", 1);
}

extern "C" void on_abort(int sig) {
  save_crash();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

void run(const Bytes& b) {
  g_current = &b;
  LLVMFuzzerTestOneInput(b.data(), b.size());
  g_current = nullptr;
}

// Pieces of the format a mutation inserts: they reach deeper than random bytes.
const char* const kTokens[] = {"#",  "##", "#R", "R", "r", "(", ")", ".", " ", "\t", "\r", "\n", "_",
                               "0",  "9",  "F",  "f", "G", "000000", "1436509052", "9223372036", "99999999999",
                               "20000000", "1FFFFFFF", "7FF", "800", "vcan0", "abcdefghijklmnop", " R", " T"};

// A libFuzzer dictionary: one token a line, name="value" or "value", with \\, \" and \xNN
// escapes; '#' lines are comments. Empty on a line it cannot read (reported, exit 2).
std::vector<std::string> read_dict(const std::filesystem::path& p) {
  std::ifstream in(p);
  if (!in) {
    std::fprintf(stderr, "fuzz driver: %s: cannot read the dictionary\n", p.c_str());
    std::exit(2);
  }
  std::vector<std::string> out;
  std::string line;
  for (std::size_t no = 1; std::getline(in, line); ++no) {
    const std::size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::size_t open = line.find('"'), close = line.rfind('"');
    if (open == std::string::npos || close <= open) {
      std::fprintf(stderr, "fuzz driver: %s:%zu: not a dictionary entry\n", p.c_str(), no);
      std::exit(2);
    }
    std::string t;
    for (std::size_t i = open + 1; i < close; ++i) {
      if (line[i] != '\\' || i + 1 >= close) {
        t.push_back(line[i]);
      } else if (line[i + 1] == 'x' && i + 3 < close) {
        t.push_back(static_cast<char>(std::stoi(line.substr(i + 2, 2), nullptr, 16)));
        i += 3;
      } else {
        t.push_back(line[++i]);
      }
    }
    out.push_back(t);
  }
  return out;
}

std::vector<std::string> g_tokens(std::begin(kTokens), std::end(kTokens));

Bytes mutate(const std::vector<Bytes>& seeds, std::mt19937_64& rng) {
  auto pick = [&](std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(rng() % n); };
  Bytes b = seeds[pick(seeds.size())];
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int k = 0; k < edits; ++k) {
    const std::size_t at = pick(b.size() + 1);
    switch (rng() % 9) {
      case 0:  // flip a bit
        if (!b.empty()) b[pick(b.size())] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
        break;
      case 1:  // a random byte
        if (!b.empty()) b[pick(b.size())] = static_cast<std::uint8_t>(rng());
        break;
      case 2:  // delete a run
        if (!b.empty()) {
          const std::size_t from = pick(b.size());
          b.erase(b.begin() + static_cast<long>(from),
                  b.begin() + static_cast<long>(std::min(b.size(), from + 1 + pick(8))));
        }
        break;
      case 3:  // insert random bytes
        for (std::size_t i = 0, n = 1 + pick(4); i < n; ++i)
          b.insert(b.begin() + static_cast<long>(std::min(at, b.size())), static_cast<std::uint8_t>(rng()));
        break;
      case 4:
      case 5: {  // insert a token
        const std::string& t = g_tokens[pick(g_tokens.size())];
        b.insert(b.begin() + static_cast<long>(at), t.begin(), t.end());
        break;
      }
      case 6: {  // splice in part of another seed
        const Bytes& o = seeds[pick(seeds.size())];
        if (!o.empty()) {
          const std::size_t from = pick(o.size());
          const std::size_t len = 1 + pick(o.size() - from);
          b.insert(b.begin() + static_cast<long>(at), o.begin() + static_cast<long>(from),
                   o.begin() + static_cast<long>(from + len));
        }
        break;
      }
      case 7:  // truncate (a last line without its newline)
        b.resize(pick(b.size() + 1));
        break;
      default:  // repeat a chunk (long lines, many lines)
        if (!b.empty()) {
          const std::size_t from = pick(b.size());
          const Bytes chunk(b.begin() + static_cast<long>(from), b.begin() + static_cast<long>(std::min(b.size(), from + 1 + pick(64))));
          for (std::size_t i = 0, n = 1 + pick(rng() % 16 == 0 ? 200 : 4); i < n; ++i)
            b.insert(b.begin() + static_cast<long>(std::min(at, b.size())), chunk.begin(), chunk.end());
        }
        break;
    }
  }
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::filesystem::path> inputs;
  long mutations = 0;
  std::uint64_t seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--mutations" && i + 1 < argc) {
      mutations = std::strtol(argv[++i], nullptr, 10);
    } else if (a == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--dict" && i + 1 < argc) {
      g_tokens = read_dict(argv[++i]);
      if (g_tokens.empty()) {
        std::fprintf(stderr, "fuzz driver: %s: no tokens\n", argv[i]);
        return 2;
      }
    } else if (std::filesystem::is_directory(a)) {
      for (const auto& e : std::filesystem::directory_iterator(a))
        if (e.is_regular_file()) inputs.push_back(e.path());
    } else if (std::filesystem::is_regular_file(a)) {
      inputs.emplace_back(a);
    } else {
      std::fprintf(stderr, "fuzz driver: %s: no such file or directory\n", a.c_str());
      return 2;
    }
  }
  std::sort(inputs.begin(), inputs.end());
  if (inputs.empty()) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR_OR_FILE... [--mutations N] [--seed S] [--dict FILE] (no inputs given)\n",
                 argv[0]);
    return 2;
  }
  const char* dir = std::getenv("FUZZ_CRASH_DIR");
  std::snprintf(g_crash_path, sizeof g_crash_path, "%s/fuzz-crash-%d.bin", dir != nullptr ? dir : ".", static_cast<int>(getpid()));
  std::signal(SIGABRT, on_abort);
  std::signal(SIGSEGV, on_abort);
#ifdef EXC_FUZZ_HAVE_DEATH_CALLBACK
  __sanitizer_set_death_callback(save_crash);
#endif
  if (LLVMFuzzerInitialize != nullptr) LLVMFuzzerInitialize(&argc, &argv);
  std::vector<Bytes> seeds;
  for (const auto& p : inputs) {
    seeds.push_back(slurp(p));
    run(seeds.back());
  }
  std::mt19937_64 rng(seed);
  for (long k = 0; k < mutations; ++k) run(mutate(seeds, rng));
  std::printf("fuzz driver: %zu corpus files and %ld mutations (seed %llu) ran without a broken invariant\n",
              seeds.size(), mutations, static_cast<unsigned long long>(seed));
  return 0;
}
