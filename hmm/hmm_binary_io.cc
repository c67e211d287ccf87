#include "hmm/hmm_binary_io.h"

#include <cstring>
#include <string>

#include "core/atomic_file.h"
#include "core/byte_io.h"
#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

constexpr char kMagic[8] = {'F', 'W', 'H', 'M', 'M', 0, 0, 0};
constexpr uint32_t kVersion = 1;

// A count of records of at least min_bytes each, checked against the bytes left.
uint32_t ReadCount(ByteReader& in, size_t min_bytes, const char* what) {
  const size_t at = in.pos();
  const auto n = in.Read<uint32_t>(what);
  if (static_cast<uint64_t>(n) * min_bytes > in.remaining()) {
    throw Error(StrCat(in.path().string(), ": byte ", at, ": ", n, " ", what, " cannot fit in the ", in.remaining(),
                       " bytes left"));
  }
  return n;
}

Eigen::VectorXd ReadVector(ByteReader& in, int size, const char* what) {
  Eigen::VectorXd v(size);
  std::memcpy(v.data(), in.Take(sizeof(double) * static_cast<size_t>(size), what), sizeof(double) * size);
  return v;
}

void AppendVector(std::string* out, const Eigen::VectorXd& v) {
  out->append(reinterpret_cast<const char*>(v.data()), sizeof(double) * static_cast<size_t>(v.size()));
}

}  // namespace

void WriteHmmModelSetBinary(const HmmModelSet& set, const fs::path& path) {
  WriteFileAtomically(path, FormatHmmModelSetBinary(set));
}

std::string FormatHmmModelSetBinary(const HmmModelSet& set) {
  set.Check();
  std::string out(kMagic, sizeof(kMagic));
  AppendBytes<uint32_t>(&out, kVersion);
  AppendBytes<int32_t>(&out, set.vector_size);
  AppendBytes<uint32_t>(&out, static_cast<uint32_t>(set.stream_widths.size()));
  for (const int w : set.stream_widths) AppendBytes<int32_t>(&out, w);
  AppendBytes<uint16_t>(&out, set.parameter_kind);
  AppendBytes<uint32_t>(&out, static_cast<uint32_t>(set.states.size()));
  for (size_t s = 0; s < set.states.size(); ++s) {
    AppendString(&out, set.state_names.empty() ? std::string() : set.state_names[s]);
    AppendVector(&out, set.states[s].mean);
    AppendVector(&out, set.states[s].variance);
  }
  AppendBytes<uint32_t>(&out, static_cast<uint32_t>(set.transitions.size()));
  for (size_t t = 0; t < set.transitions.size(); ++t) {
    AppendString(&out, set.transition_names.empty() ? std::string() : set.transition_names[t]);
    const Eigen::MatrixXd& a = set.transitions[t];
    AppendBytes<uint32_t>(&out, static_cast<uint32_t>(a.rows()));
    for (int i = 0; i < a.rows(); ++i) {
      for (int j = 0; j < a.cols(); ++j) AppendBytes<double>(&out, a(i, j));
    }
  }
  AppendBytes<uint32_t>(&out, static_cast<uint32_t>(set.models.size()));
  for (const HmmModelSet::Model& m : set.models) {
    AppendString(&out, m.name);
    AppendBytes<uint32_t>(&out, static_cast<uint32_t>(m.state_ids.size()));
    for (const int id : m.state_ids) AppendBytes<int32_t>(&out, id);
    AppendBytes<int32_t>(&out, m.transition_id);
    AppendBytes<uint32_t>(&out, static_cast<uint32_t>(m.durations.size()));
    for (const DurationGaussian& d : m.durations) {
      AppendBytes<double>(&out, d.mean_frames);
      AppendBytes<double>(&out, d.variance_frames);
    }
  }
  return out;
}

HmmModelSet ReadHmmModelSetBinary(const fs::path& path) { return ParseHmmModelSetBinary(ReadFile(path), path.string()); }

HmmModelSet ParseHmmModelSetBinary(const std::string& data, const std::string& name) {
  const fs::path path(name);
  ByteReader in(data, path);
  if (data.size() < sizeof(kMagic) || std::memcmp(data.data(), kMagic, sizeof(kMagic)) != 0) {
    throw Error(StrCat(path.string(), ": byte 0: not a facework model set (expected \"FWHMM\")"));
  }
  in.Take(sizeof(kMagic), "the magic");
  const auto version = in.Read<uint32_t>("the version");
  if (version != kVersion) {
    throw Error(StrCat(path.string(), ": byte 8: unsupported version ", version, ", expected ", kVersion));
  }
  HmmModelSet set;
  set.vector_size = in.Read<int32_t>("the vector size");
  if (set.vector_size <= 0 || set.vector_size > 100000) {
    throw Error(StrCat(path.string(), ": byte 12: vector size ", set.vector_size, "; expected 1..100000"));
  }
  const uint32_t num_streams = ReadCount(in, 4, "stream widths");
  for (uint32_t s = 0; s < num_streams; ++s) set.stream_widths.push_back(in.Read<int32_t>("a stream width"));
  set.parameter_kind = in.Read<uint16_t>("the parameter kind");
  const size_t vector_bytes = 2 * sizeof(double) * static_cast<size_t>(set.vector_size);
  const uint32_t num_states = ReadCount(in, 4 + vector_bytes, "states");
  bool any_state_name = false;
  for (uint32_t s = 0; s < num_states; ++s) {
    set.state_names.push_back(in.ReadString("a state name"));
    any_state_name |= !set.state_names.back().empty();
    DiagonalGaussian g;
    g.mean = ReadVector(in, set.vector_size, "a state mean");
    g.variance = ReadVector(in, set.vector_size, "a state variance");
    set.states.push_back(std::move(g));
  }
  if (!any_state_name) set.state_names.clear();
  const uint32_t num_transitions = ReadCount(in, 8, "transition matrices");
  bool any_transition_name = false;
  for (uint32_t t = 0; t < num_transitions; ++t) {
    set.transition_names.push_back(in.ReadString("a transition matrix name"));
    any_transition_name |= !set.transition_names.back().empty();
    const size_t at = in.pos();
    const auto n = in.Read<uint32_t>("a transition matrix size");
    if (n < 3 || static_cast<uint64_t>(n) * n * sizeof(double) > in.remaining()) {
      throw Error(StrCat(path.string(), ": byte ", at, ": transition matrix ", t, " of size ", n,
                         "; expected 3 or more that fits in the file"));
    }
    Eigen::MatrixXd a(n, n);
    for (uint32_t i = 0; i < n; ++i) {
      for (uint32_t j = 0; j < n; ++j) a(i, j) = in.Read<double>("a transition probability");
    }
    set.transitions.push_back(std::move(a));
  }
  if (!any_transition_name) set.transition_names.clear();
  const uint32_t num_models = ReadCount(in, 16, "models");
  for (uint32_t k = 0; k < num_models; ++k) {
    HmmModelSet::Model m;
    m.name = in.ReadString("a model name");
    const size_t at = in.pos();
    const uint32_t num_model_states = ReadCount(in, 4, "model states");
    for (uint32_t s = 0; s < num_model_states; ++s) {
      const int id = in.Read<int32_t>("a state index");
      if (id < 0 || static_cast<uint32_t>(id) >= num_states) {
        throw Error(StrCat(path.string(), ": byte ", in.pos() - 4, ": model ", Quote(m.name), " state ", s + 1,
                           " is state ", id, "; expected 0..", static_cast<int64_t>(num_states) - 1));
      }
      m.state_ids.push_back(id);
    }
    m.transition_id = in.Read<int32_t>("a transition index");
    if (m.transition_id < 0 || static_cast<uint32_t>(m.transition_id) >= num_transitions) {
      throw Error(StrCat(path.string(), ": byte ", in.pos() - 4, ": model ", Quote(m.name), " uses transition matrix ",
                         m.transition_id, "; expected 0..", static_cast<int64_t>(num_transitions) - 1));
    }
    const uint32_t num_durations = ReadCount(in, 16, "state durations");
    if (num_durations != 0 && num_durations != num_model_states) {
      throw Error(StrCat(path.string(), ": byte ", at, ": model ", Quote(m.name), " has ", num_model_states,
                         " states and ", num_durations, " durations; expected none or one per state"));
    }
    for (uint32_t d = 0; d < num_durations; ++d) {
      DurationGaussian g;
      g.mean_frames = in.Read<double>("a duration mean");
      g.variance_frames = in.Read<double>("a duration variance");
      m.durations.push_back(g);
    }
    set.models.push_back(std::move(m));
  }
  if (!in.AtEnd()) {
    throw Error(StrCat(path.string(), ": byte ", in.pos(), ": ", in.remaining(),
                       " bytes after the last model; expected the end of the file"));
  }
  try {
    set.Check();
  } catch (const Error& e) {
    throw Error(StrCat(path.string(), ": ", e.what()));
  }
  return set;
}

}  // namespace facework
