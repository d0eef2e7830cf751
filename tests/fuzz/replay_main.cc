// A driver for the fuzz targets in builds without libFuzzer (gcc, the default and sanitizer
// builds; docs/fuzzing.md). It runs every file of the corpus once, then random mutations of
// them until the time budget is spent: no coverage guidance, but the same entry point, the
// same corpus and, in the sanitizer build, the same checks. Runs are repeatable from the seed.
// Before each run the input is written to `<target>.input` in the working directory, so that
// the input of a crash or a hang is left there.
//
//   <target> [-seconds=N] [-seed=S] [-max_len=BYTES] [-rss_limit_mb=MB] PATH...

#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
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

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace {

using Bytes = std::vector<uint8_t>;

struct Options {
  double seconds = 3.0;
  uint64_t seed = 1;
  size_t max_len = 1 << 20;
  long rss_limit_mb = 2048;
  std::vector<std::string> paths;
};

bool ParseFlag(const char* arg, const char* name, std::string* value) {
  const size_t n = std::strlen(name);
  if (std::strncmp(arg, name, n) != 0 || arg[n] != '=') return false;
  *value = arg + n + 1;
  return true;
}

Options ParseOptions(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    std::string v;
    if (ParseFlag(argv[i], "-seconds", &v)) {
      o.seconds = std::stod(v);
    } else if (ParseFlag(argv[i], "-seed", &v)) {
      o.seed = std::stoull(v);
    } else if (ParseFlag(argv[i], "-max_len", &v)) {
      o.max_len = std::stoull(v);
    } else if (ParseFlag(argv[i], "-rss_limit_mb", &v)) {
      o.rss_limit_mb = std::stol(v);
    } else if (argv[i][0] == '-') {
      std::fprintf(stderr, "unknown flag %s\n", argv[i]);
      std::exit(2);
    } else {
      o.paths.emplace_back(argv[i]);
    }
  }
  return o;
}

Bytes ReadFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::vector<Bytes> LoadCorpus(const std::vector<std::string>& paths) {
  std::vector<std::filesystem::path> files;
  for (const std::string& p : paths) {
    if (std::filesystem::is_directory(p)) {
      for (const auto& e : std::filesystem::directory_iterator(p)) {
        if (e.is_regular_file()) files.push_back(e.path());
      }
    } else {
      files.emplace_back(p);
    }
  }
  std::sort(files.begin(), files.end());  // a fixed order, so that a seed repeats a run
  std::vector<Bytes> corpus;
  for (const auto& f : files) corpus.push_back(ReadFile(f));
  return corpus;
}

long PeakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024;
}

/// One to four of libFuzzer's simpler mutations: bit flips, bytes set to random or boundary
/// values, insertion, erasure, duplication of a range, truncation, splicing with another entry.
Bytes Mutate(const std::vector<Bytes>& corpus, std::mt19937_64& rng, size_t max_len) {
  auto pick = [&rng](size_t n) { return n == 0 ? 0 : static_cast<size_t>(rng() % n); };
  Bytes b = corpus.empty() ? Bytes{} : corpus[pick(corpus.size())];
  static constexpr uint8_t kBoundary[] = {0x00, 0x01, 0x7f, 0x80, 0xfe, 0xff};
  const int count = 1 + static_cast<int>(rng() % 4);
  for (int m = 0; m < count; ++m) {
    switch (rng() % 8) {
      case 0:
        if (!b.empty()) b[pick(b.size())] ^= static_cast<uint8_t>(1u << (rng() % 8));
        break;
      case 1:
        if (!b.empty()) b[pick(b.size())] = static_cast<uint8_t>(rng());
        break;
      case 2:
        if (!b.empty()) b[pick(b.size())] = kBoundary[pick(std::size(kBoundary))];
        break;
      case 3: {  // a 32-bit field set to a boundary value
        if (b.size() >= 4) {
          const uint32_t values[] = {0, 1, 0x7fffffffu, 0x80000000u, 0xffffffffu};
          const uint32_t v = values[pick(std::size(values))];
          std::memcpy(&b[pick(b.size() - 3)], &v, 4);
        }
        break;
      }
      case 4: {
        const size_t at = pick(b.size() + 1);
        const size_t n = 1 + pick(16);
        Bytes ins(n);
        for (uint8_t& c : ins) c = static_cast<uint8_t>(rng());
        b.insert(b.begin() + static_cast<long>(at), ins.begin(), ins.end());
        break;
      }
      case 5:
        if (!b.empty()) {
          const size_t at = pick(b.size());
          const size_t n = 1 + pick(std::min<size_t>(b.size() - at, 64));
          b.erase(b.begin() + static_cast<long>(at), b.begin() + static_cast<long>(at + n));
        }
        break;
      case 6:
        if (!b.empty()) {
          const size_t at = pick(b.size());
          const size_t n = 1 + pick(std::min<size_t>(b.size() - at, 64));
          const Bytes range(b.begin() + static_cast<long>(at),
                            b.begin() + static_cast<long>(at + n));
          const size_t to = pick(b.size() + 1);
          b.insert(b.begin() + static_cast<long>(to), range.begin(), range.end());
        }
        break;
      case 7:
        if (rng() % 2 == 0) {
          b.resize(pick(b.size() + 1));
        } else if (!corpus.empty()) {
          const Bytes& other = corpus[pick(corpus.size())];
          const size_t from = pick(other.size() + 1);
          b.resize(pick(b.size() + 1));
          b.insert(b.end(), other.begin() + static_cast<long>(from), other.end());
        }
        break;
    }
  }
  if (b.size() > max_len) b.resize(max_len);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = ParseOptions(argc, argv);
  const std::vector<Bytes> corpus = LoadCorpus(o.paths);
  const std::string name = std::filesystem::path(argv[0]).filename().string();
  const std::string input_path = name + ".input";
  const int fd = ::open(input_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) {
    std::perror(input_path.c_str());
    return 2;
  }
  auto run = [&](const Bytes& b) {
    // The page cache keeps the bytes if the target crashes; nothing needs syncing.
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, b.data(), b.size(), 0) < 0) {
      std::perror(input_path.c_str());
      std::exit(2);
    }
    LLVMFuzzerTestOneInput(b.data(), b.size());
  };
  std::printf(
      "%s: %zu corpus inputs, then mutations for %.1f s (seed %llu); each input is "
      "written to %s before it runs\n",
      name.c_str(), corpus.size(), o.seconds, static_cast<unsigned long long>(o.seed),
      input_path.c_str());
  std::fflush(stdout);
  for (const Bytes& b : corpus) run(b);
  const long corpus_rss = PeakRssMb();

  std::mt19937_64 rng(o.seed);
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                            std::chrono::duration<double>(o.seconds));
  uint64_t runs = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    run(Mutate(corpus, rng, o.max_len));
    if (++runs % 256 == 0 && PeakRssMb() > o.rss_limit_mb) break;
  }
  const long rss = PeakRssMb();
  ::close(fd);
  std::printf(
      "%s: %zu corpus inputs and %llu mutated inputs ran; peak RSS %ld MB (%ld MB after "
      "the corpus)\n",
      name.c_str(), corpus.size(), static_cast<unsigned long long>(runs), rss, corpus_rss);
  if (rss > o.rss_limit_mb) {
    std::printf(
        "%s: FAILED: peak RSS %ld MB is over the limit of %ld MB; the last input is in "
        "%s\n",
        name.c_str(), rss, o.rss_limit_mb, input_path.c_str());
    return 1;
  }
  return 0;
}
