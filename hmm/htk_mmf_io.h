#ifndef FACEWORK_HMM_HTK_MMF_IO_H_
#define FACEWORK_HMM_HTK_MMF_IO_H_

#include <filesystem>
#include <string>
#include <string_view>

#include "hmm/hmm_model.h"

namespace facework {

// HTK master macro files in text form (The HTK Book, ch. 7 "HMM Definition
// Files", §7.10 for the grammar), the subset that holds an HmmModelSet:
//
//   ~o <STREAMINFO> S w_1 .. w_S <VECSIZE> n <NULLD> <USER_D_A> <DIAGC>
//   ~s "name"  <MEAN> n ... <VARIANCE> n ... [<GCONST> g]     (a shared state)
//   ~t "name"  <TRANSP> N+2  (N+2)^2 probabilities            (a shared matrix)
//   ~h "name"  <BEGINHMM> <NUMSTATES> N+2
//              <STATE> 2 (~s "name" | [<STREAM> 1] <MEAN> ... <VARIANCE> ...)
//              ... <STATE> N+1 ...
//              (~t "name" | <TRANSP> N+2 ...)
//              <ENDHMM>
//
// Reading accepts what HTK and HTS write in this subset:
//   - keywords in any case, glued or not ("<VECSIZE> 5<NULLD><USER><DIAGC>");
//   - global options in ~o or at the start of an HMM (<VECSIZE>,
//     <STREAMINFO>, <MSDINFO> with every stream continuous, <HMMSETID>,
//     <NULLD>, <DIAGC>, any HTK parameter kind such as <USER_D_A>);
//   - macro definitions ~o ~s ~t ~v ~u ~m and references to them (a macro is
//     defined before it is used, as HTK requires); ~v ~u ~m are expanded;
//     macros that nothing uses, like HTS's variance floors ~v "varFloor1",
//     are read and dropped (unused ~s and ~t are kept in the pools);
//   - states with one stream or with <STREAM> s for each of S streams,
//     <NUMMIXES> all 1, <MIXTURE> 1 with weight 1, <SWEIGHTS>/~w (ignored);
//   - <GCONST>, checked against the variances (see MmfReadOptions);
//   - names quoted ("a-b+c", with \" and \\ escapes) or bare;
//   - comments: '#' beginning a token skips to the end of the line (a
//     facework extension; HTK does not write them).
// Anything else (mixtures, full covariances, tied mixtures, discrete HMMs,
// regression trees, binary MMFs, <DURATION> vectors) is an error.
//
// Pool order. States and matrices are numbered in the order of first use,
// walking the HMMs in file order; macros that no HMM uses follow, in the
// order of definition. ~s and ~t macro names become state_names and
// transition_names; inline states and matrices are unnamed.
//
// Writing uses a macro for every state or matrix that is named or used other
// than exactly once (unnamed ones get the name "state<id>" or "trans<id>",
// made unique), inline definitions for the others, and numbers in the
// shortest form that reads back exactly. Hence Parse(Format(set)) == set for
// a set whose pools are in first-use order with named shared entries (every
// set this library builds).
struct MmfReadOptions {
  // Compare each <GCONST> with Σ_d log(2π σ²_d) of its stream and throw when
  // they differ by more than max(1e-3, 1e-5 |g|) (HTK computes it in single
  // precision). false: <GCONST> is read and ignored.
  bool check_gconst = true;
};

// Parses the text of an MMF. Throws facework::Error
// "<name_for_errors>:<line>: expected ..., got ..." on any syntax error,
// unsupported construct, undefined or redefined macro, size mismatch, or an
// invalid value, and when the resulting set fails HmmModelSet::Check() (then
// without a line). An MMF without <VECSIZE> or without HMMs is an error.
HmmModelSet ParseHtkMmf(std::string_view text, const std::string& name_for_errors, const MmfReadOptions& options = {});

// Reads and parses the file at path; messages start with path.string().
HmmModelSet ReadHtkMmf(const std::filesystem::path& path, const MmfReadOptions& options = {});

// The text of an MMF holding set (see above). Throws facework::Error when
// set.Check() fails. Durations are not written here (see below).
std::string FormatHtkMmf(const HmmModelSet& set);

// Writes FormatHtkMmf(set) to path atomically.
void WriteHtkMmf(const HmmModelSet& set, const std::filesystem::path& path);

// Duration models in HTS's layout (HTS Training.pl, the duration MMF
// dur.mmf): one HMM per phone model, of the same name, with a single
// emitting state whose N streams of width 1 hold the N state durations:
//   ~o <STREAMINFO> N 1 .. 1 <VECSIZE> N <NULLD><USER><DIAGC>
//   ~h "a"  <BEGINHMM> <NUMSTATES> 3 <STATE> 2
//           <STREAM> 1 <MEAN> 1 m_1 <VARIANCE> 1 v_1 ... <STREAM> N ...
//           <TRANSP> 3 0 1 0 / 0 0 1 / 0 0 0 <ENDHMM>
// in frames. MakeDurationModelSet() builds that set from the durations of a
// model set (the models that have durations; all must have the same N),
// ApplyDurationModelSet() copies them back; both are read and written with
// the MMF functions above. Throws facework::Error when the models with
// durations differ in N, or none has durations.
HmmModelSet MakeDurationModelSet(const HmmModelSet& set);

// Sets the durations of every model of `set` named in `durations` (an MMF
// in the layout above). Throws facework::Error naming the source and the
// model when a model is not in set, has more than one emitting state, or its
// vector size differs from the model's number of states; set is then left
// as it was.
void ApplyDurationModelSet(const HmmModelSet& durations, const std::string& name_for_errors, HmmModelSet* set);

// Convenience: the duration MMF of set, and reading one into set.
void WriteHtkDurationMmf(const HmmModelSet& set, const std::filesystem::path& path);
void ReadHtkDurationMmf(const std::filesystem::path& path, HmmModelSet* set);

}  // namespace facework

#endif  // FACEWORK_HMM_HTK_MMF_IO_H_
