#ifndef FACEWORK_HMM_PHONE_QUESTIONS_H_
#define FACEWORK_HMM_PHONE_QUESTIONS_H_

#include <map>
#include <set>
#include <string>
#include <vector>

#include "segmentation/phone_classes.h"

namespace facework {

// The phone that stands for a missing neighbour at an utterance edge in a
// triphone name (TriphoneName() in training_data.h: "x-_+b").
inline constexpr char kEdgeContext[] = "x";

// Which phone of a triphone "l-c+r" a question is about.
enum class ContextPosition { kLeft, kCentre, kRight };

// The three phones of a triphone name "l-c+r" (HTK/HTS notation).
struct TriphoneContext {
  std::string left;
  std::string centre;
  std::string right;
};

// Splits "l-c+r" at the first '-' and the last '+'. Returns false (and
// leaves *context unspecified) when the name is not of that form with three
// non-empty parts, e.g. for a phone "a" or HTK's biphones "l-c" and "c+r".
bool ParseTriphone(const std::string& name, TriphoneContext* context);

// A yes/no question about one phone of a triphone, as HTK's HHEd QS command
// defines them (The HTK Book §10.5, "Tree-based clustering"): "is the left /
// central / right phone in this set?". Named HTS-style "L-<set>", "C-<set>",
// "R-<set>" (e.g. "L-bilabial", "C-a", "R-x").
struct PhoneQuestion {
  std::string name;
  ContextPosition position = ContextPosition::kCentre;
  std::set<std::string> phones;

  // True when the phone of context at position is in phones.
  bool Matches(const TriphoneContext& context) const;

  bool operator==(const PhoneQuestion& other) const {
    return name == other.name && position == other.position && phones == other.phones;
  }
  bool operator!=(const PhoneQuestion& other) const { return !(*this == other); }
};

// The question set of a phone set, for decision-tree state tying. For each
// position P in L, C, R (in that order), questions "P-<name>" about:
//   1. every class of the phone set (its phones; the classes in name order),
//   2. every union of classes in `unions` (union name -> class names; the
//      phone set file of the virtual speaker defines none, so by default
//      there are none; e.g. {"vowel": {"rounded_vowel", "unrounded_vowel"}}),
//   3. every single phone (in name order),
//   4. for L and R only, the utterance edge kEdgeContext ("L-x", "R-x").
// This is HTS's question file in miniature (its questions.hed asks about
// classes, unions of them and every phone, at each context position).
//
// Throws facework::Error when the phone set is empty or uses the phone
// "x" (it would be mistaken for an utterance edge), when a union names a
// class the phone set does not have (listing the classes it has) or is
// empty, and when two questions would get the same name (a union, class or
// phone sharing a name).
std::vector<PhoneQuestion> MakePhoneQuestions(const PhoneClassMap& classes,
                                              const std::map<std::string, std::vector<std::string>>& unions = {});

// The phone set a question set is about: every phone some question names,
// except the edge context "x". For questions from MakePhoneQuestions() this is
// exactly the phone set (every phone has its own question).
std::set<std::string> QuestionPhones(const std::vector<PhoneQuestion>& questions);

// The phones of a triphone name that are neither in phones nor, for the
// left and right context, the edge "x", each once, in the order l, c, r;
// empty when all are known. A name
// that is not "l-c+r" gives {name}.
std::vector<std::string> UnknownPhones(const std::string& triphone, const std::set<std::string>& phones);

}  // namespace facework

#endif  // FACEWORK_HMM_PHONE_QUESTIONS_H_
