#include "hmm/decision_tree_io.h"

#include <algorithm>
#include <map>
#include <optional>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

std::string Pattern(ContextPosition position, const std::string& phone) {
  switch (position) {
    case ContextPosition::kLeft:
      return phone + "-*";
    case ContextPosition::kCentre:
      return "*-" + phone + "+*";
    case ContextPosition::kRight:
      return "*+" + phone;
  }
  return phone;
}

// Tokens: quoted strings, '{', '}', ',', and bare words (anything else up to
// white space or one of those).
struct Token {
  enum Kind { kEnd, kQuoted, kWord, kOpen, kClose, kComma } kind = kEnd;
  std::string text;
  int line = 0;
};

class Scanner {
 public:
  Scanner(std::string_view text, std::string name) : text_(text), name_(std::move(name)) {}

  const std::string& name() const { return name_; }

  Token Next() {
    if (peeked_) {
      Token t = std::move(*peeked_);
      peeked_.reset();
      return t;
    }
    SkipSpace();
    Token t;
    t.line = line_;
    if (pos_ >= text_.size()) return t;
    const char c = text_[pos_];
    if (c == '{' || c == '}' || c == ',') {
      ++pos_;
      t.kind = c == '{' ? Token::kOpen : c == '}' ? Token::kClose : Token::kComma;
      t.text = std::string(1, c);
      return t;
    }
    if (c == '"') {
      const size_t end = text_.find('"', pos_ + 1);
      const size_t newline = text_.find('\n', pos_ + 1);
      if (end == std::string_view::npos || (newline != std::string_view::npos && newline < end)) {
        Fail(line_, "expected a closing '\"' on the same line, got none");
      }
      t.kind = Token::kQuoted;
      t.text = std::string(text_.substr(pos_ + 1, end - pos_ - 1));
      pos_ = end + 1;
      return t;
    }
    const size_t begin = pos_;
    while (pos_ < text_.size() && !IsSpace(text_[pos_]) && text_[pos_] != '{' && text_[pos_] != '}' &&
           text_[pos_] != ',' && text_[pos_] != '"') {
      ++pos_;
    }
    t.kind = Token::kWord;
    t.text = std::string(text_.substr(begin, pos_ - begin));
    return t;
  }

  const Token& Peek() {
    if (!peeked_) peeked_ = Next();
    return *peeked_;
  }

  // Reads a tree header "{*}[n]" whose '{' the caller has seen as the next
  // token; returns n.
  int TreeHeader(int line) {
    FACEWORK_CHECK(peeked_ && peeked_->kind == Token::kOpen);
    peeked_.reset();
    const size_t begin = pos_ - 1;
    const size_t close = text_.find(']', pos_);
    const size_t newline = text_.find('\n', pos_);
    const std::string header(
        text_.substr(begin, close == std::string_view::npos || (newline != std::string_view::npos && newline < close)
                                ? std::min(newline, text_.size()) - begin
                                : close + 1 - begin));
    if (header.rfind("{*}[", 0) != 0 || header.back() != ']' || header.size() < 6) {
      Fail(line, StrCat("expected a tree header {*}[n], got ", Quote(header)));
    }
    const std::string number = header.substr(4, header.size() - 5);
    int n = 0;
    for (const char c : number) {
      if (c < '0' || c > '9' || n > 100000) Fail(line, StrCat("expected a state number in ", Quote(header)));
      n = n * 10 + (c - '0');
    }
    if (n < 2) Fail(line, StrCat("expected an emitting state number >= 2 in ", Quote(header), ", got ", n));
    pos_ = begin + header.size();
    return n;
  }

  [[noreturn]] void Fail(int line, const std::string& message) const {
    throw Error(StrCat(name_, ":", line, ": ", message));
  }
  [[noreturn]] void Expected(const std::string& what, const Token& got) const {
    Fail(got.line, StrCat("expected ", what, ", got ", got.kind == Token::kEnd ? "the end of the file" : Quote(got.text)));
  }

 private:
  static bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
  void SkipSpace() {
    while (pos_ < text_.size()) {
      if (text_[pos_] == '\n') {
        ++line_;
        ++pos_;
      } else if (IsSpace(text_[pos_])) {
        ++pos_;
      } else if (text_.compare(pos_, 2, "//") == 0) {
        while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
      } else {
        break;
      }
    }
  }

  std::string_view text_;
  std::string name_;
  size_t pos_ = 0;
  int line_ = 1;
  std::optional<Token> peeked_;
};

// The position and phone of one QS pattern, or false.
bool ParsePattern(const std::string& p, ContextPosition* position, std::string* phone) {
  if (p.size() > 4 && p.compare(0, 2, "*-") == 0 && p.compare(p.size() - 2, 2, "+*") == 0) {
    *position = ContextPosition::kCentre;
    *phone = p.substr(2, p.size() - 4);
  } else if (p.size() > 2 && p.compare(p.size() - 2, 2, "-*") == 0) {
    *position = ContextPosition::kLeft;
    *phone = p.substr(0, p.size() - 2);
  } else if (p.size() > 2 && p.compare(0, 2, "*+") == 0) {
    *position = ContextPosition::kRight;
    *phone = p.substr(2);
  } else {
    return false;
  }
  return !phone->empty() && phone->find_first_of("*-+?") == std::string::npos;
}

PhoneQuestion ParseQuestion(Scanner* scanner) {
  const Token name = scanner->Next();
  if (name.kind != Token::kQuoted && name.kind != Token::kWord) scanner->Expected("a question name after QS", name);
  PhoneQuestion q;
  q.name = name.text;
  const Token open = scanner->Next();
  if (open.kind != Token::kOpen) scanner->Expected(StrCat("'{' after QS ", Quote(q.name)), open);
  bool first = true;
  while (true) {
    const Token t = scanner->Next();
    if (t.kind == Token::kClose && !first) break;
    if (t.kind != Token::kQuoted && t.kind != Token::kWord) {
      scanner->Expected(StrCat("a pattern \"l-*\", \"*-c+*\" or \"*+r\" in QS ", Quote(q.name)), t);
    }
    ContextPosition position;
    std::string phone;
    if (!ParsePattern(t.text, &position, &phone)) {
      scanner->Expected(StrCat("a pattern \"l-*\", \"*-c+*\" or \"*+r\" in QS ", Quote(q.name)), t);
    }
    if (!first && position != q.position) {
      scanner->Fail(t.line, StrCat("QS ", Quote(q.name), ": pattern ", Quote(t.text),
                                   " is about another phone of the triphone than the first pattern"));
    }
    q.position = position;
    q.phones.insert(phone);
    first = false;
    const Token sep = scanner->Next();
    if (sep.kind == Token::kClose) break;
    if (sep.kind != Token::kComma) scanner->Expected(StrCat("',' or '}' in QS ", Quote(q.name)), sep);
  }
  return q;
}

// A tree as read: internal nodes by id, children as ids or leaf names.
struct RawNode {
  int question = -1;
  std::string no, yes;  // "-3" or a leaf name
  bool no_is_leaf = false, yes_is_leaf = false;
  int line = 0;
};

bool IsNodeId(const std::string& s, int* id) {
  if (s.empty() || s.size() > 9) return false;
  size_t i = s[0] == '-' ? 1 : 0;
  if (i == s.size()) return false;
  int value = 0;
  for (; i < s.size(); ++i) {
    if (s[i] < '0' || s[i] > '9') return false;
    value = value * 10 + (s[i] - '0');
  }
  *id = s[0] == '-' ? -value : value;
  return true;
}

DecisionTree ParseTree(int state, int header_line, const std::map<std::string, int>& questions, Scanner* scanner) {
  DecisionTree tree;
  tree.state_position = state - 2;
  const Token first = scanner->Next();
  if (first.kind == Token::kQuoted) {
    tree.nodes.push_back(DecisionTreeNode{-1, -1, -1, first.text});
    return tree;
  }
  if (first.kind != Token::kOpen) scanner->Expected(StrCat("'{' or a leaf name after {*}[", state, "]"), first);
  std::map<int, RawNode> raw;
  std::map<int, int> references;  // id -> times referenced as a child
  while (true) {
    const Token id_token = scanner->Next();
    if (id_token.kind == Token::kClose) break;
    int id = 0;
    if (id_token.kind != Token::kWord || !IsNodeId(id_token.text, &id) || id > 0) {
      scanner->Expected(StrCat("a node id 0, -1, -2, ... or '}' in the tree of state ", state), id_token);
    }
    if (raw.count(id) != 0) scanner->Fail(id_token.line, StrCat("node ", id, " is defined twice"));
    RawNode node;
    node.line = id_token.line;
    const Token q = scanner->Next();
    if (q.kind != Token::kQuoted && q.kind != Token::kWord) scanner->Expected("a question name", q);
    const auto it = questions.find(q.text);
    if (it == questions.end()) {
      scanner->Fail(q.line, StrCat("node ", id, " asks question ", Quote(q.text), ", which no QS line defines"));
    }
    node.question = it->second;
    for (int branch = 0; branch < 2; ++branch) {
      const Token child = scanner->Next();
      int child_id = 0;
      std::string& target = branch == 0 ? node.no : node.yes;
      bool& is_leaf = branch == 0 ? node.no_is_leaf : node.yes_is_leaf;
      if (child.kind == Token::kQuoted) {
        target = child.text;
        is_leaf = true;
      } else if (child.kind == Token::kWord && IsNodeId(child.text, &child_id) && child_id < 0) {
        target = child.text;
        if (++references[child_id] > 1) scanner->Fail(child.line, StrCat("node ", child_id, " is referenced twice"));
      } else {
        scanner->Expected(StrCat("a child node id < 0 or a quoted leaf name (", branch == 0 ? "no" : "yes",
                                 " branch of node ", id, ")"),
                          child);
      }
    }
    raw[id] = std::move(node);
  }
  if (raw.count(0) == 0) scanner->Fail(header_line, StrCat("the tree of state ", state, " has no root node 0"));
  for (const auto& [id, count] : references) {
    if (raw.count(id) == 0) {
      scanner->Fail(header_line, StrCat("the tree of state ", state, " refers to node ", id, ", never defined"));
    }
  }
  for (const auto& [id, node] : raw) {
    if (id != 0 && references.count(id) == 0) {
      scanner->Fail(node.line, StrCat("node ", id, " is defined but no node refers to it"));
    }
  }
  // Canonical preorder, "no" before "yes".
  struct Builder {
    const std::map<int, RawNode>& raw;
    DecisionTree* tree;
    int Leaf(const std::string& name) {
      tree->nodes.push_back(DecisionTreeNode{-1, -1, -1, name});
      return static_cast<int>(tree->nodes.size()) - 1;
    }
    int Internal(int id) {
      const RawNode& r = raw.at(id);
      const int index = static_cast<int>(tree->nodes.size());
      tree->nodes.emplace_back();
      int child_id = 0;
      const int no = r.no_is_leaf ? Leaf(r.no) : (IsNodeId(r.no, &child_id), Internal(child_id));
      const int yes = r.yes_is_leaf ? Leaf(r.yes) : (IsNodeId(r.yes, &child_id), Internal(child_id));
      tree->nodes[static_cast<size_t>(index)] = DecisionTreeNode{r.question, no, yes, ""};
      return index;
    }
  };
  Builder{raw, &tree}.Internal(0);
  return tree;
}

// The QS lines, then the trees (see the header).
std::string FormatTrees(const std::vector<PhoneQuestion>& questions, const std::vector<DecisionTree>& tree_list) {
  std::string out;
  for (const PhoneQuestion& q : questions) {
    std::vector<std::string> patterns;
    for (const std::string& p : q.phones) patterns.push_back(Quoted(Pattern(q.position, p)));
    out += StrCat("QS ", Quoted(q.name), " { ", Join(patterns, ","), " }\n");
  }
  for (const DecisionTree& tree : tree_list) {
    out += StrCat("\n{*}[", tree.state_position + 2, "]\n");
    if (tree.nodes.front().is_leaf()) {
      out += "   " + Quoted(tree.nodes.front().leaf) + "\n";
      continue;
    }
    // Internal nodes numbered 0, -1, -2, ... in preorder.
    std::vector<int> ids(tree.nodes.size(), 0);
    int next = 0;
    for (size_t n = 0; n < tree.nodes.size(); ++n) {
      if (!tree.nodes[n].is_leaf()) ids[n] = -(next++);
    }
    auto ref = [&](int child) {
      const DecisionTreeNode& c = tree.nodes[static_cast<size_t>(child)];
      return c.is_leaf() ? Quoted(c.leaf) : StrCat(ids[static_cast<size_t>(child)]);
    };
    out += "{\n";
    for (size_t n = 0; n < tree.nodes.size(); ++n) {
      const DecisionTreeNode& node = tree.nodes[n];
      if (node.is_leaf()) continue;
      std::string id = StrCat(ids[n]);
      std::string question = Quoted(questions[static_cast<size_t>(node.question)].name);
      std::string no = ref(node.no);
      id.insert(0, id.size() < 4 ? 4 - id.size() : 0, ' ');
      question.resize(std::max<size_t>(question.size(), 28), ' ');
      no.resize(std::max<size_t>(no.size(), 12), ' ');
      out += StrCat(id, " ", question, " ", no, " ", ref(node.yes), "\n");
    }
    out += "}\n";
  }
  return out;
}

}  // namespace

std::string FormatStateTyingTrees(const StateTyingTrees& trees) {
  trees.Check();
  return FormatTrees(trees.questions, trees.trees);
}

std::string FormatDurationTree(const StateTyingTrees& trees) {
  trees.Check();
  FACEWORK_CHECK(trees.has_duration_tree());
  DecisionTree tree = trees.duration_tree;
  tree.state_position = 0;
  return FormatTrees(trees.questions, {tree});
}

void WriteDurationTree(const StateTyingTrees& trees, const std::filesystem::path& path) {
  WriteFileAtomically(path, FormatDurationTree(trees));
}

void ReadDurationTree(const std::filesystem::path& path, const HmmModelSet& set, StateTyingTrees* trees) {
  FACEWORK_CHECK(trees != nullptr);
  const std::string name = path.string();
  const std::string text = ReadFile(path);
  // The layout is that of the state trees: parse it as such, with one tree.
  StateTyingTrees parsed = ParseStateTyingTrees(text, name);
  if (parsed.trees.size() != 1 || parsed.trees[0].state_position != 0) {
    throw Error(StrCat(name, ": expected one duration tree {*}[2], got ", parsed.trees.size(), " tree(s)"));
  }
  if (!(parsed.questions == trees->questions)) {
    throw Error(StrCat(name, ": its QS lines differ from the state trees' questions"));
  }
  StateTyingTrees result = *trees;
  result.duration_tree = std::move(parsed.trees[0]);
  try {
    result.RestoreDurationLeaves(set);
    result.Check();
  } catch (const Error& e) {
    throw Error(StrCat(name, ": ", e.what()));
  }
  *trees = std::move(result);
}


StateTyingTrees ParseStateTyingTrees(std::string_view text, const std::string& name_for_errors) {
  Scanner scanner(text, name_for_errors);
  StateTyingTrees trees;
  std::map<std::string, int> question_index;
  std::map<int, int> tree_lines;  // state -> header line
  while (true) {
    const Token& t = scanner.Peek();
    if (t.kind == Token::kEnd) break;
    const int line = t.line;
    if (t.kind == Token::kWord && t.text == "QS") {
      scanner.Next();
      if (!trees.trees.empty()) scanner.Fail(line, "expected the QS lines before the trees, got QS after a tree");
      PhoneQuestion q = ParseQuestion(&scanner);
      if (!question_index.emplace(q.name, static_cast<int>(trees.questions.size())).second) {
        scanner.Fail(line, StrCat("question ", Quote(q.name), " is defined twice"));
      }
      trees.questions.push_back(std::move(q));
    } else if (t.kind == Token::kOpen) {
      const int state = scanner.TreeHeader(line);
      if (!tree_lines.emplace(state, line).second) {
        scanner.Fail(line, StrCat("a second tree for state ", state, " (the first at line ", tree_lines[state], ")"));
      }
      trees.trees.push_back(ParseTree(state, line, question_index, &scanner));
    } else {
      scanner.Expected("QS or a tree header {*}[n]", scanner.Next());
    }
  }
  if (trees.trees.empty()) throw Error(StrCat(name_for_errors, ": expected at least one tree {*}[n], got none"));
  std::stable_sort(trees.trees.begin(), trees.trees.end(),
                   [](const DecisionTree& a, const DecisionTree& b) { return a.state_position < b.state_position; });
  try {
    trees.Check();
  } catch (const Error& e) {
    throw Error(StrCat(name_for_errors, ": ", e.what()));
  }
  return trees;
}

void WriteStateTyingTrees(const StateTyingTrees& trees, const std::filesystem::path& path) {
  WriteFileAtomically(path, FormatStateTyingTrees(trees));
}

StateTyingTrees ReadStateTyingTrees(const std::filesystem::path& path) {
  return ParseStateTyingTrees(ReadFile(path), path.string());
}

}  // namespace facework
