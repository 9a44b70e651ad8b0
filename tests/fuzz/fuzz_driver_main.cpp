// Standalone driver for a libFuzzer target where there is no libFuzzer (g++): runs every file of
// the seed corpus, then deterministic random mutations of them (libFuzzer-like: bit flips, byte
// edits, inserted tokens of the format, duplicated and spliced lines), so ctest replays the
// corpus and some distance around it on every build. The real fuzzer: tools/fuzz.sh.
//   fuzz_driver CORPUS_DIR_OR_FILE... [--mutations N] [--seed S]
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), {});
}

void run(const Bytes& b) { LLVMFuzzerTestOneInput(b.data(), b.size()); }

// Pieces of the format a mutation inserts: they reach deeper than random bytes.
const char* const kTokens[] = {"#",  "##", "#R", "R", "r", "(", ")", ".", " ", "\t", "\r", "\n", "_",
                               "0",  "9",  "F",  "f", "G", "000000", "1436509052", "9223372036", "99999999999",
                               "20000000", "1FFFFFFF", "7FF", "800", "vcan0", "abcdefghijklmnop", " R", " T"};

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
        const std::string t = kTokens[pick(std::size(kTokens))];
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
    std::fprintf(stderr, "usage: %s CORPUS_DIR_OR_FILE... [--mutations N] [--seed S] (no inputs given)\n", argv[0]);
    return 2;
  }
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
