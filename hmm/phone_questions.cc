#include "hmm/phone_questions.h"

#include <algorithm>

#include "core/error.h"
#include "core/strings.h"

namespace facework {

bool ParseTriphone(const std::string& name, TriphoneContext* context) {
  const size_t minus = name.find('-');
  const size_t plus = name.rfind('+');
  if (minus == std::string::npos || plus == std::string::npos || plus <= minus + 1 || minus == 0 ||
      plus + 1 == name.size()) {
    return false;
  }
  context->left = name.substr(0, minus);
  context->centre = name.substr(minus + 1, plus - minus - 1);
  context->right = name.substr(plus + 1);
  return true;
}

bool PhoneQuestion::Matches(const TriphoneContext& context) const {
  switch (position) {
    case ContextPosition::kLeft:
      return phones.count(context.left) != 0;
    case ContextPosition::kCentre:
      return phones.count(context.centre) != 0;
    case ContextPosition::kRight:
      return phones.count(context.right) != 0;
  }
  return false;
}

std::vector<PhoneQuestion> MakePhoneQuestions(const PhoneClassMap& classes,
                                              const std::map<std::string, std::vector<std::string>>& unions) {
  if (classes.empty()) throw Error("phone questions: the phone set is empty");
  if (classes.count(kEdgeContext) != 0) {
    throw Error(StrCat("phone questions: the phone set has a phone ", Quote(kEdgeContext),
                       ", which names the utterance edge in triphones; rename it"));
  }
  std::map<std::string, std::set<std::string>> by_class;
  for (const auto& [phone, phone_class] : classes) by_class[phone_class].insert(phone);
  std::vector<std::pair<std::string, std::set<std::string>>> sets(by_class.begin(), by_class.end());
  for (const auto& [name, members] : unions) {
    if (members.empty()) throw Error(StrCat("phone questions: union ", Quote(name), " has no class"));
    std::set<std::string> phones;
    for (const std::string& c : members) {
      const auto it = by_class.find(c);
      if (it == by_class.end()) {
        std::vector<std::string> known;
        for (const auto& entry : by_class) known.push_back(entry.first);
        throw Error(StrCat("phone questions: union ", Quote(name), ": class ", Quote(c),
                           " is not a class of the phone set (its classes: ", Join(known, ", "), ")"));
      }
      phones.insert(it->second.begin(), it->second.end());
    }
    sets.emplace_back(name, std::move(phones));
  }
  for (const auto& entry : classes) sets.emplace_back(entry.first, std::set<std::string>{entry.first});

  std::vector<PhoneQuestion> questions;
  std::set<std::string> names;
  const std::pair<ContextPosition, const char*> positions[] = {
      {ContextPosition::kLeft, "L-"}, {ContextPosition::kCentre, "C-"}, {ContextPosition::kRight, "R-"}};
  for (const auto& entry : positions) {
    // Named copies: a C++17 lambda cannot capture structured bindings.
    const ContextPosition position = entry.first;
    const char* const prefix = entry.second;
    auto add = [&](const std::string& name, const std::set<std::string>& phones) {
      PhoneQuestion q{prefix + name, position, phones};
      if (!names.insert(q.name).second) {
        throw Error(StrCat("phone questions: two questions are named ", Quote(q.name),
                           " (a class, union or phone shares the name ", Quote(name), ")"));
      }
      questions.push_back(std::move(q));
    };
    for (const auto& [name, phones] : sets) add(name, phones);
    if (position != ContextPosition::kCentre) add(kEdgeContext, {kEdgeContext});
  }
  return questions;
}

std::set<std::string> QuestionPhones(const std::vector<PhoneQuestion>& questions) {
  std::set<std::string> phones;
  for (const PhoneQuestion& q : questions) phones.insert(q.phones.begin(), q.phones.end());
  phones.erase(kEdgeContext);
  return phones;
}

std::vector<std::string> UnknownPhones(const std::string& triphone, const std::set<std::string>& phones) {
  TriphoneContext context;
  if (!ParseTriphone(triphone, &context)) return {triphone};
  std::vector<std::string> unknown;
  auto note = [&](const std::string& phone, bool edge_allowed) {
    if ((edge_allowed && phone == kEdgeContext) || phones.count(phone) != 0) return;
    if (std::find(unknown.begin(), unknown.end(), phone) == unknown.end()) unknown.push_back(phone);
  };
  note(context.left, true);
  note(context.centre, false);
  note(context.right, true);
  return unknown;
}

}  // namespace facework
