// What the HMM benchmarks (bench_hmm_training_eval, bench_hmm_synthesis_eval,
// bench_phasing_eval) share: their common command-line options and the
// loading of the virtual speaker's corpus as `facework synth corpus` writes
// it (samples/corpus_generator.h):
//   corpus.json                          utterances: id, set, params, labels
//   params/<id>.ftraj                    measured parameters (with noise)
//   ground_truth/params/<id>.ftraj       the generator's parameters
//   ground_truth/gestural/<id>.TextGrid  true gestural boundaries
//   ground_truth/boundaries.csv          one row per generated boundary
// Header-only: each benchmark is a single-source program.
#ifndef FACEWORK_BENCH_HMM_CORPUS_H_
#define FACEWORK_BENCH_HMM_CORPUS_H_

#include <algorithm>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/json_reader.h"
#include "core/strings.h"
#include "core/trajectory_io.h"
#include "hmm/alignment.h"
#include "hmm/delta_windows.h"
#include "hmm/training_data.h"
#include "segmentation/tier_io.h"

namespace facework {

// The options every corpus benchmark takes; a program's own arguments
// struct derives from it.
struct CorpusBenchArgs {
  std::filesystem::path corpus = "/tmp/corpus";  // --corpus: the corpus folder
  int threads = 2;                               // --threads: worker threads
};

// Returns the value that follows the current option on the command line;
// throws facework::Error "<option>: expected a value" when there is none.
using NextArgValue = std::function<std::string()>;

// Parses argv[1] .. argv[argc - 1]: --corpus DIR and --threads N into *args,
// every other option through own(option, next), which reads the option's
// value, if it takes one, with next() and returns false for an option it
// does not know. Throws facework::Error "unknown argument <option>" for
// those; what own throws, and std::stoi's std::invalid_argument on a
// --threads that is not a number, go through.
inline void ParseCorpusBenchArgs(int argc, char** argv, CorpusBenchArgs* args,
                                 const std::function<bool(const std::string&, const NextArgValue&)>& own) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const NextArgValue next = [&]() -> std::string {
      if (i + 1 >= argc) throw Error(StrCat(a, ": expected a value"));
      return argv[++i];
    };
    if (a == "--corpus") {
      args->corpus = next();
    } else if (a == "--threads") {
      args->threads = std::stoi(next());
    } else if (!own(a, next)) {
      throw Error("unknown argument " + a);
    }
  }
}

// The body of a benchmark's main(): returns run(argc, argv), or prints
// "<program>: <what>" to stderr and returns 1 when it throws.
inline int RunBenchMain(const char* program, int (*run)(int, char**), int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", program, e.what());
    return 1;
  }
}

// One utterance of the corpus.
struct CorpusUtterance {
  TrainingUtterance data;           // features, phone labels at the acoustic boundaries
  TimeBase time_base;               // frame 0 of data
  std::vector<double> acoustic_s;   // n + 1 acoustic boundaries [s]
  std::vector<double> gestural_s;   // n + 1 true gestural boundaries [s], empty if unknown
  std::vector<std::string> phones;  // the n phone labels
};

// The corpus's utterances by set ("test", every other set is training) and
// the names of the channels trained on.
struct HmmCorpus {
  std::vector<CorpusUtterance> train;
  std::vector<CorpusUtterance> test;
  std::vector<std::string> channels;
};

// Which parameters LoadHmmCorpus reads.
struct HmmCorpusOptions {
  // The measured parameters (the utterance's "params", with noise) instead
  // of the generator's ground_truth/params/<id>.ftraj.
  bool measured = false;
  // A channel to leave out (e.g. "smile"), or empty: all of them.
  std::string drop_channel;
  // Whether to read ground_truth/gestural/<id>.TextGrid into gestural_s.
  bool read_gestural = true;
};

// `t` without channel `name` (the frames and validity of the others kept);
// `t` itself when it has no such channel.
inline Trajectory DropChannel(const Trajectory& t, const std::string& name) {
  const std::optional<int> drop = t.FindChannel(name);
  if (!drop) return t;
  std::vector<std::string> names;
  std::vector<int> keep;
  for (int c = 0; c < t.num_channels(); ++c) {
    if (c == *drop) continue;
    names.push_back(t.channel_names()[static_cast<size_t>(c)]);
    keep.push_back(c);
  }
  Trajectory out(t.time_base(), names, t.num_frames());
  for (int64_t f = 0; f < t.num_frames(); ++f) {
    for (size_t c = 0; c < keep.size(); ++c) {
      if (t.IsValid(f, keep[c])) {
        out.Set(f, static_cast<int>(c), t.value(f, keep[c]));
      } else {
        out.SetInvalid(f, static_cast<int>(c));
      }
    }
  }
  return out;
}

// Reads the utterances of corpus.json under `root` into corpus->train and
// corpus->test (appending, in the file's order) and sets corpus->channels:
// per utterance its parameters (see options), the tier "phones" of its
// labels, the features with `windows` (MakeTrainingUtterance) and, when
// options.read_gestural and the file exists with a tier "gestural" of as
// many intervals as "phones", the true gestural boundaries. Throws
// facework::Error naming the file on a missing or malformed file, and
// "<labels>: expected a tier "phones"" when there is none.
inline void LoadHmmCorpus(const std::filesystem::path& root, const DeltaWindows& windows,
                          const HmmCorpusOptions& options, HmmCorpus* corpus) {
  namespace fs = std::filesystem;
  const fs::path index = root / "corpus.json";
  const nlohmann::json json = JsonValue::ParseFile(index);
  const JsonValue index_root(json, index.string(), "");
  const JsonValue list = index_root.Member("utterances");
  for (size_t i = 0; i < list.ArraySize(); ++i) {
    const JsonValue u = list.Element(i);
    const std::string id = u.Member("id").Identifier();
    Trajectory trajectory = ReadTrajectory(options.measured ? root / u.Member("params").String()
                                                            : root / "ground_truth" / "params" / (id + ".ftraj"));
    if (!options.drop_channel.empty()) trajectory = DropChannel(trajectory, options.drop_channel);
    corpus->channels = trajectory.channel_names();
    const TierDocument doc = ReadTiers(root / u.Member("labels").String());
    const IntervalTier* phones = doc.FindIntervalTier("phones");
    if (phones == nullptr) throw Error(StrCat(u.Member("labels").String(), ": expected a tier \"phones\""));
    CorpusUtterance utt;
    utt.data = MakeTrainingUtterance(id, trajectory, *phones, windows);
    utt.time_base = UtteranceTimeBase(trajectory, *phones);
    utt.acoustic_s = phones->Boundaries();
    utt.phones = phones->Labels();
    const fs::path gestural = root / "ground_truth" / "gestural" / (id + ".TextGrid");
    if (options.read_gestural && fs::exists(gestural)) {
      const TierDocument g = ReadTiers(gestural);
      const IntervalTier* tier = g.FindIntervalTier("gestural");
      if (tier != nullptr && tier->size() == phones->size()) utt.gestural_s = tier->Boundaries();
    }
    (u.Member("set").String() == "test" ? corpus->test : corpus->train).push_back(std::move(utt));
  }
}

// The training data of `utterances` (copies, in order).
inline std::vector<TrainingUtterance> DataOf(const std::vector<CorpusUtterance>& utterances) {
  std::vector<TrainingUtterance> data;
  for (const CorpusUtterance& u : utterances) data.push_back(u.data);
  return data;
}

// ground_truth/boundaries.csv: comma-separated fields without quoting, a
// header line, then one row per boundary the generator placed.
struct BoundaryTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  // rows with fewer fields than the header are left out

  // The index of column `name`; throws facework::Error
  // "boundaries.csv: expected a column "<name>"" when there is none.
  size_t Column(const std::string& name) const {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw Error(StrCat("boundaries.csv: expected a column ", Quote(name)));
    return static_cast<size_t>(it - header.begin());
  }
};

// The fields of one CSV line, split at every comma.
inline std::vector<std::string> SplitCsv(const std::string& s) {
  std::vector<std::string> fields;
  std::stringstream stream(s);
  std::string field;
  while (std::getline(stream, field, ',')) fields.push_back(field);
  return fields;
}

// Reads `root`/ground_truth/boundaries.csv, or nullopt when the file is
// missing or has not even a header line.
inline std::optional<BoundaryTable> ReadBoundaryTable(const std::filesystem::path& root) {
  std::ifstream csv(root / "ground_truth" / "boundaries.csv");
  std::string line;
  if (!std::getline(csv, line)) return std::nullopt;
  BoundaryTable table;
  table.header = SplitCsv(line);
  while (std::getline(csv, line)) {
    std::vector<std::string> fields = SplitCsv(line);
    if (fields.size() >= table.header.size()) table.rows.push_back(std::move(fields));
  }
  return table;
}

}  // namespace facework

#endif  // FACEWORK_BENCH_HMM_CORPUS_H_
