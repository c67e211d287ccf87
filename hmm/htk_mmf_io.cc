#include "hmm/htk_mmf_io.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;

// ---------------------------------------------------------------------------
// Tokens of HTK's text HMM definition language (HTK Book §7.10): macro types
// "~h", keywords "<MEAN>" (upper-cased here), quoted strings and bare words
// (numbers and unquoted names).
enum class TokenKind { kMacro, kKeyword, kString, kWord, kEnd };

struct Token {
  TokenKind kind = TokenKind::kEnd;
  std::string text;
  int line = 0;
};

std::string Describe(const Token& token) {
  switch (token.kind) {
    case TokenKind::kMacro:
      return "~" + token.text;
    case TokenKind::kKeyword:
      return "<" + token.text + ">";
    case TokenKind::kString:
      return Quote(token.text);
    case TokenKind::kWord:
      return Quote(token.text);
    case TokenKind::kEnd:
      return "the end of the file";
  }
  return "";
}

class Scanner {
 public:
  Scanner(std::string_view text, std::string name) : text_(text), name_(std::move(name)) { Advance(); }

  const Token& peek() const { return current_; }
  Token Next() {
    Token token = current_;
    Advance();
    return token;
  }
  const std::string& name() const { return name_; }

  [[noreturn]] void Fail(int line, const std::string& message) const {
    throw Error(StrCat(name_, ":", line, ": ", message));
  }
  [[noreturn]] void Expected(const std::string& what) const {
    Fail(current_.line, StrCat("expected ", what, ", got ", Describe(current_)));
  }

  bool PeekKeyword(std::string_view keyword) const {
    return current_.kind == TokenKind::kKeyword && current_.text == keyword;
  }
  bool PeekMacro(char type) const {
    return current_.kind == TokenKind::kMacro && current_.text.size() == 1 && current_.text[0] == type;
  }
  void ExpectKeyword(std::string_view keyword) {
    if (!PeekKeyword(keyword)) Expected(StrCat("<", keyword, ">"));
    Advance();
  }
  // A macro name: a quoted string or a bare word.
  std::string Name(const std::string& what) {
    if (current_.kind != TokenKind::kString && current_.kind != TokenKind::kWord) Expected(what);
    return Next().text;
  }
  double Number(const std::string& what) {
    if (current_.kind != TokenKind::kWord) Expected(what);
    double value = 0;
    const std::string& word = current_.text;
    const char* begin = word.data();
    if (*begin == '+') ++begin;
    const auto [end, ec] = std::from_chars(begin, word.data() + word.size(), value);
    if (ec != std::errc() || end != word.data() + word.size() || !std::isfinite(value)) {
      Expected(StrCat(what, " (a finite number)"));
    }
    Advance();
    return value;
  }
  // Throws, at `line`, unless `numbers` more numbers fit in the rest of the
  // text (a number and a separator each): a declared size is checked so
  // before anything that large is allocated. `what` names the size.
  void ExpectRoomFor(int64_t numbers, int line, const std::string& what) const {
    if (numbers > NumbersLeft()) {
      Fail(line, StrCat(what, " needs ", numbers, " numbers, the rest of the file holds at most ", NumbersLeft()));
    }
  }
  // At most how many numbers the text after the current token can hold (the
  // current token, if a word, is one of them).
  int64_t NumbersLeft() const {
    return static_cast<int64_t>(text_.size() - std::min(pos_, text_.size())) / 2 + 1;
  }
  int Integer(const std::string& what, int min_value) {
    const int line = current_.line;
    const std::string word = current_.text;
    const double value = Number(what);
    if (value != std::floor(value) || value < min_value || value > 1e9) {
      Fail(line, StrCat("expected ", what, " (an integer >= ", min_value, "), got ", Quote(word)));
    }
    return static_cast<int>(value);
  }

 private:
  void Advance() {
    SkipSpaceAndComments();
    current_ = Token();
    current_.line = line_;
    if (pos_ >= text_.size()) return;
    const char c = text_[pos_];
    if (c == '~') {
      if (pos_ + 1 >= text_.size() || !std::isalpha(static_cast<unsigned char>(text_[pos_ + 1]))) {
        Fail(line_, "expected a macro type letter after '~'");
      }
      current_.kind = TokenKind::kMacro;
      current_.text = std::string(1, static_cast<char>(std::tolower(static_cast<unsigned char>(text_[pos_ + 1]))));
      pos_ += 2;
    } else if (c == '<') {
      const size_t close = text_.find('>', pos_);
      const size_t newline = text_.find('\n', pos_);
      if (close == std::string_view::npos || (newline != std::string_view::npos && newline < close)) {
        Fail(line_, "expected '>' closing a keyword");
      }
      current_.kind = TokenKind::kKeyword;
      for (size_t i = pos_ + 1; i < close; ++i) {
        current_.text += static_cast<char>(std::toupper(static_cast<unsigned char>(text_[i])));
      }
      pos_ = close + 1;
    } else if (c == '"') {
      current_.kind = TokenKind::kString;
      ++pos_;
      while (true) {
        if (pos_ >= text_.size() || text_[pos_] == '\n') Fail(current_.line, "expected '\"' closing a name");
        char ch = text_[pos_++];
        if (ch == '"') break;
        if (ch == '\\' && pos_ < text_.size()) ch = text_[pos_++];
        current_.text += ch;
      }
    } else {
      current_.kind = TokenKind::kWord;
      while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_])) && text_[pos_] != '<' &&
             text_[pos_] != '"' && text_[pos_] != '~') {
        current_.text += text_[pos_++];
      }
    }
  }

  void SkipSpaceAndComments() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n') {
        ++line_;
        ++pos_;
      } else if (std::isspace(static_cast<unsigned char>(c))) {
        ++pos_;
      } else if (c == '#') {
        while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
      } else {
        return;
      }
    }
  }

  std::string_view text_;
  std::string name_;
  size_t pos_ = 0;
  int line_ = 1;
  Token current_;
};

// ---------------------------------------------------------------------------
// The parser. States and matrices are built as values, then pooled by first
// use (see the header).

struct StreamPdf {
  std::optional<Eigen::VectorXd> mean;
  std::optional<Eigen::VectorXd> variance;
};

struct ParsedHmm {
  std::string name;
  int line = 0;
  // Per emitting state: a ~s macro name, or an inline Gaussian.
  std::vector<std::string> state_macros;
  std::vector<DiagonalGaussian> inline_states;
  std::string transition_macro;
  Eigen::MatrixXd inline_transition;
};

class MmfParser {
 public:
  MmfParser(std::string_view text, const std::string& name, const MmfReadOptions& options)
      : scanner_(text, name), options_(options) {}

  HmmModelSet Parse() {
    while (scanner_.peek().kind != TokenKind::kEnd) {
      const Token& token = scanner_.peek();
      if (token.kind == TokenKind::kKeyword && token.text == "BEGINHMM") {
        scanner_.Fail(token.line, "expected ~h \"name\" before <BEGINHMM>");
      }
      if (token.kind != TokenKind::kMacro) scanner_.Expected("a macro definition (~o, ~h, ~s, ~t, ~v, ~u, ~m)");
      const int line = token.line;
      const char type = scanner_.Next().text[0];
      switch (type) {
        case 'o':
          ParseGlobalOptions(true);
          break;
        case 'h':
          ParseHmm(line);
          break;
        case 's':
          DefineState(line);
          break;
        case 't':
          DefineTransition(line);
          break;
        case 'v':
          DefineVector(line, "VARIANCE", &variance_macros_);
          break;
        case 'u':
          DefineVector(line, "MEAN", &mean_macros_);
          break;
        case 'm':
          DefineMixPdf(line);
          break;
        default:
          scanner_.Fail(line, StrCat("expected a macro of type ~o ~h ~s ~t ~v ~u ~m, got ~", type,
                                     " (not supported by facework)"));
      }
    }
    return Build();
  }

 private:
  [[noreturn]] void Fail(int line, const std::string& message) const { scanner_.Fail(line, message); }

  int VectorSizeOrFail(int line) const {
    if (!vector_size_) Fail(line, "expected <VECSIZE> (in ~o or the HMM) before the first mean or variance");
    return *vector_size_;
  }
  const std::vector<int>& StreamWidths(int line) {
    if (stream_widths_.empty()) stream_widths_ = {VectorSizeOrFail(line)};
    return stream_widths_;
  }

  // Options of ~o, or at the start of an HMM (then `required` is false and
  // no option at all is fine).
  void ParseGlobalOptions(bool required) {
    bool any = false;
    while (scanner_.peek().kind == TokenKind::kKeyword) {
      const Token token = scanner_.peek();
      const std::string& key = token.text;
      if (key == "VECSIZE") {
        scanner_.Next();
        const int n = scanner_.Integer("a vector size", 1);
        if (vector_size_ && *vector_size_ != n) {
          Fail(token.line, StrCat("<VECSIZE> ", n, " differs from the earlier <VECSIZE> ", *vector_size_));
        }
        vector_size_ = n;
      } else if (key == "STREAMINFO") {
        scanner_.Next();
        const int s = scanner_.Integer("a number of streams", 1);
        std::vector<int> widths;
        for (int i = 0; i < s; ++i) widths.push_back(scanner_.Integer(StrCat("the width of stream ", i + 1), 1));
        if (!stream_widths_.empty() && stream_widths_ != widths) {
          Fail(token.line, "<STREAMINFO> differs from the earlier <STREAMINFO>");
        }
        stream_widths_ = widths;
      } else if (key == "MSDINFO") {
        scanner_.Next();
        const int s = scanner_.Integer("a number of streams", 1);
        for (int i = 0; i < s; ++i) {
          const int line = scanner_.peek().line;
          if (scanner_.Integer(StrCat("the MSD flag of stream ", i + 1), 0) != 0) {
            Fail(line, StrCat("expected stream ", i + 1,
                              " to be continuous (MSD flag 0); multi-space distributions are not supported"));
          }
        }
      } else if (key == "HMMSETID") {
        scanner_.Next();
        scanner_.Name("an HMM set identifier");
      } else if (key == "NULLD" || key == "DIAGC") {
        scanner_.Next();
      } else if (key == "POISSOND" || key == "GAMMAD" || key == "GEND" || key == "FULLC" || key == "INVDIAGC" ||
                 key == "LLTC" || key == "XFORMC") {
        Fail(token.line, StrCat("expected <NULLD> and <DIAGC>, got <", key,
                                "> (only diagonal covariances without HTK duration models are supported)"));
      } else if (IsParmKind(key)) {
        scanner_.Next();
        parameter_kind_ = ParseHtkParmKind(key);
      } else {
        break;
      }
      any = true;
    }
    if (required && !any) scanner_.Expected("global options (<VECSIZE>, <STREAMINFO>, <USER>, ...) after ~o");
  }

  static bool IsParmKind(const std::string& key) {
    try {
      ParseHtkParmKind(key);
      return true;
    } catch (const Error&) {
      return false;
    }
  }

  Eigen::VectorXd ParseVector(const std::string& keyword, int expected_size, const std::string& what) {
    const int line = scanner_.peek().line;
    scanner_.ExpectKeyword(keyword);
    const int size_line = scanner_.peek().line;
    const std::string size_what = StrCat("the size of the ", what);
    const int n = scanner_.Integer(size_what, 0);
    scanner_.ExpectRoomFor(n, size_line, StrCat(size_what, " ", n));
    if (expected_size >= 0 && n != expected_size) {
      Fail(line, StrCat("expected <", keyword, "> ", expected_size, " for the ", what, ", got <", keyword, "> ", n));
    }
    Eigen::VectorXd v(n);
    for (int i = 0; i < n; ++i) v[i] = scanner_.Number(StrCat("element ", i + 1, " of the ", what));
    return v;
  }

  void DefineVector(int line, const std::string& keyword, std::map<std::string, Eigen::VectorXd>* macros) {
    const std::string name = scanner_.Name("a macro name");
    if (macros->count(name) != 0) Fail(line, StrCat("macro ", Quote(name), " is defined twice"));
    Eigen::VectorXd v = ParseVector(keyword, -1, StrCat("macro ", Quote(name)));
    if (keyword == "VARIANCE") CheckVariances(v, line, StrCat("macro ", Quote(name)));
    longest_macro_vector_ = std::max<int64_t>(longest_macro_vector_, v.size());
    (*macros)[name] = std::move(v);
  }

  void CheckVariances(const Eigen::VectorXd& v, int line, const std::string& what) const {
    for (int64_t i = 0; i < v.size(); ++i) {
      if (!(v[i] > 0.0)) Fail(line, StrCat(what, ": variance ", i + 1, " must be > 0, got ", v[i]));
    }
  }

  // mixpdf = ~m macro | mean cov [<GCONST> float], for a stream of `width`.
  StreamPdf ParseMixPdf(int width, const std::string& what) {
    if (scanner_.PeekMacro('m')) {
      const int line = scanner_.Next().line;
      const std::string name = scanner_.Name("a ~m macro name");
      const auto it = mixpdf_macros_.find(name);
      if (it == mixpdf_macros_.end()) Fail(line, StrCat("~m ", Quote(name), " is not defined"));
      if (it->second.mean->size() != width) {
        Fail(line, StrCat(what, ": ~m ", Quote(name), " has size ", it->second.mean->size(), ", expected ", width));
      }
      return it->second;
    }
    StreamPdf pdf;
    pdf.mean = ReferenceOrVector('u', "MEAN", mean_macros_, width, what + " mean");
    const int var_line = scanner_.peek().line;
    if (scanner_.peek().kind == TokenKind::kKeyword && scanner_.peek().text != "VARIANCE") {
      Fail(var_line, StrCat(what, ": expected <VARIANCE> or ~v, got <", scanner_.peek().text,
                            "> (only diagonal covariances are supported)"));
    }
    pdf.variance = ReferenceOrVector('v', "VARIANCE", variance_macros_, width, what + " variance");
    CheckVariances(*pdf.variance, var_line, what);
    if (scanner_.PeekKeyword("GCONST")) {
      const int line = scanner_.Next().line;
      const double given = scanner_.Number("a <GCONST> value");
      if (options_.check_gconst) {
        double expected = 0.0;
        for (int64_t d = 0; d < pdf.variance->size(); ++d) expected += std::log(kTwoPi * (*pdf.variance)[d]);
        if (std::abs(given - expected) > std::max(1e-3, 1e-5 * std::abs(expected))) {
          Fail(line, StrCat(what, ": <GCONST> ", FormatDouble(given), " does not match the variances, expected ",
                            FormatDouble(expected), " (sum of log(2 pi variance))"));
        }
      }
    }
    return pdf;
  }

  Eigen::VectorXd ReferenceOrVector(char macro_type, const std::string& keyword,
                                    const std::map<std::string, Eigen::VectorXd>& macros, int width,
                                    const std::string& what) {
    if (scanner_.PeekMacro(macro_type)) {
      const int line = scanner_.Next().line;
      const std::string name = scanner_.Name(StrCat("a ~", macro_type, " macro name"));
      const auto it = macros.find(name);
      if (it == macros.end()) Fail(line, StrCat("~", macro_type, " ", Quote(name), " is not defined"));
      if (it->second.size() != width) {
        Fail(line,
             StrCat(what, ": ~", macro_type, " ", Quote(name), " has size ", it->second.size(), ", expected ", width));
      }
      return it->second;
    }
    return ParseVector(keyword, width, what);
  }

  void DefineMixPdf(int line) {
    const std::string name = scanner_.Name("a macro name");
    if (mixpdf_macros_.count(name) != 0) Fail(line, StrCat("macro ", Quote(name), " is defined twice"));
    // A ~m macro belongs to one stream, whose width its <MEAN> gives.
    StreamPdf pdf;
    pdf.mean = ReferenceOrVector('u', "MEAN", mean_macros_, -1, StrCat("~m ", Quote(name), " mean"));
    const int width = static_cast<int>(pdf.mean->size());
    const int var_line = scanner_.peek().line;
    pdf.variance = ReferenceOrVector('v', "VARIANCE", variance_macros_, width, StrCat("~m ", Quote(name), " variance"));
    CheckVariances(*pdf.variance, var_line, StrCat("~m ", Quote(name)));
    if (scanner_.PeekKeyword("GCONST")) {
      scanner_.Next();
      scanner_.Number("a <GCONST> value");
    }
    mixpdf_macros_[name] = std::move(pdf);
  }

  // stateinfo without the ~s alternative: [<NUMMIXES>] [<SWEIGHTS>] stream+.
  DiagonalGaussian ParseStateInfo(const std::string& what) {
    const int line = scanner_.peek().line;
    const std::vector<int> widths = StreamWidths(line);
    const int num_streams = static_cast<int>(widths.size());
    int total = 0;
    for (const int w : widths) total += w;
    if (total != *vector_size_) {
      Fail(line, StrCat("the stream widths (<STREAMINFO>) sum to ", total, ", expected <VECSIZE> ", *vector_size_));
    }
    if (scanner_.PeekKeyword("NUMMIXES")) {
      scanner_.Next();
      for (int s = 0; s < num_streams; ++s) {
        const int mix_line = scanner_.peek().line;
        if (scanner_.Integer("a number of mixtures", 1) != 1) {
          Fail(mix_line, StrCat(what,
                                ": expected one mixture component per stream (Gaussian mixtures are not "
                                "supported)"));
        }
      }
    }
    if (scanner_.PeekKeyword("SWEIGHTS")) {
      ParseVector("SWEIGHTS", num_streams, "stream weights");
    } else if (scanner_.PeekMacro('w')) {
      Fail(scanner_.peek().line, "~w stream weight macros are not supported");
    }
    // Each stream's mean and variance follow inline or come from macros
    // defined before: <VECSIZE> beyond both is no vector this file can hold,
    // and is refused before it is allocated.
    if (*vector_size_ > std::max(scanner_.NumbersLeft(), longest_macro_vector_)) {
      Fail(scanner_.peek().line, StrCat(what, ": <VECSIZE> ", *vector_size_,
                                        " is longer than any mean or variance the rest of the file can hold"));
    }
    DiagonalGaussian g;
    g.mean.resize(*vector_size_);
    g.variance.resize(*vector_size_);
    int offset = 0;
    for (int s = 0; s < num_streams; ++s) {
      const std::string stream_what = num_streams == 1 ? what : StrCat(what, " stream ", s + 1);
      if (scanner_.PeekKeyword("STREAM")) {
        const int stream_line = scanner_.Next().line;
        const int k = scanner_.Integer("a stream number", 1);
        if (k != s + 1) Fail(stream_line, StrCat(what, ": expected <STREAM> ", s + 1, ", got <STREAM> ", k));
      } else if (num_streams > 1) {
        scanner_.Expected(StrCat("<STREAM> ", s + 1));
      }
      if (scanner_.PeekKeyword("MIXTURE")) {
        const int mix_line = scanner_.Next().line;
        const int k = scanner_.Integer("a mixture number", 1);
        const double weight = scanner_.Number("a mixture weight");
        if (k != 1 || std::abs(weight - 1.0) > 1e-6) {
          Fail(mix_line, StrCat(what, ": expected <MIXTURE> 1 1.0 (one component), got <MIXTURE> ", k, " ", weight));
        }
      } else if (scanner_.peek().kind == TokenKind::kKeyword &&
                 (scanner_.peek().text == "TMIX" || scanner_.peek().text == "DPROB")) {
        Fail(scanner_.peek().line, StrCat("<", scanner_.peek().text,
                                          "> (tied-mixture and discrete HMMs) is not "
                                          "supported"));
      }
      const StreamPdf pdf = ParseMixPdf(widths[static_cast<size_t>(s)], stream_what);
      g.mean.segment(offset, widths[static_cast<size_t>(s)]) = *pdf.mean;
      g.variance.segment(offset, widths[static_cast<size_t>(s)]) = *pdf.variance;
      offset += widths[static_cast<size_t>(s)];
    }
    if (scanner_.PeekKeyword("DURATION") || scanner_.PeekMacro('d')) {
      Fail(scanner_.peek().line, "<DURATION> state duration vectors are not supported (use a duration MMF)");
    }
    return g;
  }

  void DefineState(int line) {
    const std::string name = scanner_.Name("a ~s macro name");
    if (state_macros_.count(name) != 0) Fail(line, StrCat("~s ", Quote(name), " is defined twice"));
    state_macros_[name] = ParseStateInfo(StrCat("~s ", Quote(name)));
    state_macro_order_.push_back(name);
  }

  Eigen::MatrixXd ParseTransP(int expected_size, const std::string& what) {
    const int line = scanner_.peek().line;
    scanner_.ExpectKeyword("TRANSP");
    const int n = scanner_.Integer("the size of the transition matrix", 3);
    scanner_.ExpectRoomFor(static_cast<int64_t>(n) * n, line, StrCat(what, ": <TRANSP> ", n));
    if (expected_size >= 0 && n != expected_size) {
      Fail(line, StrCat(what, ": expected <TRANSP> ", expected_size, " (<NUMSTATES>), got <TRANSP> ", n));
    }
    Eigen::MatrixXd a(n, n);
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        const int value_line = scanner_.peek().line;
        a(i, j) = scanner_.Number(StrCat("transition probability (", i + 1, ", ", j + 1, ")"));
        if (a(i, j) < 0.0 || a(i, j) > 1.0) {
          Fail(value_line, StrCat(what, ": transition (", i + 1, ", ", j + 1, ") must be in [0, 1], got ", a(i, j)));
        }
      }
    }
    return a;
  }

  void DefineTransition(int line) {
    const std::string name = scanner_.Name("a ~t macro name");
    if (transition_macros_.count(name) != 0) Fail(line, StrCat("~t ", Quote(name), " is defined twice"));
    transition_macros_[name] = {ParseTransP(-1, StrCat("~t ", Quote(name))), line};
    transition_macro_order_.push_back(name);
  }

  void ParseHmm(int line) {
    ParsedHmm hmm;
    hmm.name = scanner_.Name("an HMM name after ~h");
    hmm.line = line;
    for (const ParsedHmm& other : hmms_) {
      if (other.name == hmm.name) Fail(line, StrCat("~h ", Quote(hmm.name), " is defined twice"));
    }
    const std::string what = StrCat("~h ", Quote(hmm.name));
    scanner_.ExpectKeyword("BEGINHMM");
    ParseGlobalOptions(false);
    scanner_.ExpectKeyword("NUMSTATES");
    const int num_states = scanner_.Integer("the number of states", 3);
    for (int i = 2; i < num_states; ++i) {
      const int state_line = scanner_.peek().line;
      scanner_.ExpectKeyword("STATE");
      const int k = scanner_.Integer("a state number", 2);
      if (k != i) Fail(state_line, StrCat(what, ": expected <STATE> ", i, ", got <STATE> ", k));
      if (scanner_.PeekMacro('s')) {
        const int ref_line = scanner_.Next().line;
        const std::string name = scanner_.Name("a ~s macro name");
        if (state_macros_.count(name) == 0) Fail(ref_line, StrCat("~s ", Quote(name), " is not defined"));
        hmm.state_macros.push_back(name);
        hmm.inline_states.emplace_back();
      } else {
        hmm.state_macros.emplace_back();
        hmm.inline_states.push_back(ParseStateInfo(StrCat(what, " state ", i)));
      }
    }
    if (scanner_.PeekMacro('r') || scanner_.PeekKeyword("REGTREE")) {
      Fail(scanner_.peek().line, "regression class trees are not supported");
    }
    if (scanner_.PeekMacro('t')) {
      const int ref_line = scanner_.Next().line;
      const std::string name = scanner_.Name("a ~t macro name");
      const auto it = transition_macros_.find(name);
      if (it == transition_macros_.end()) Fail(ref_line, StrCat("~t ", Quote(name), " is not defined"));
      if (it->second.first.rows() != num_states) {
        Fail(ref_line, StrCat(what, ": ~t ", Quote(name), " is ", it->second.first.rows(), " x ",
                              it->second.first.rows(), ", expected <NUMSTATES> ", num_states));
      }
      hmm.transition_macro = name;
    } else {
      hmm.inline_transition = ParseTransP(num_states, what);
    }
    if (scanner_.PeekKeyword("DURATION") || scanner_.PeekMacro('d')) {
      Fail(scanner_.peek().line, "<DURATION> vectors are not supported (use a duration MMF)");
    }
    scanner_.ExpectKeyword("ENDHMM");
    hmms_.push_back(std::move(hmm));
  }

  HmmModelSet Build() {
    if (!vector_size_) throw Error(StrCat(scanner_.name(), ": expected <VECSIZE> in the global options"));
    if (hmms_.empty()) throw Error(StrCat(scanner_.name(), ": expected at least one HMM (~h)"));
    HmmModelSet set;
    set.vector_size = *vector_size_;
    set.stream_widths = StreamWidths(0);
    set.parameter_kind = parameter_kind_;
    std::map<std::string, int> state_ids;
    std::map<std::string, int> transition_ids;
    bool named = false;
    auto add_state = [&](const DiagonalGaussian& g, const std::string& name) {
      set.states.push_back(g);
      set.state_names.push_back(name);
      named = named || !name.empty();
      return static_cast<int>(set.states.size()) - 1;
    };
    bool transition_named = false;
    auto add_transition = [&](const Eigen::MatrixXd& a, const std::string& name) {
      set.transitions.push_back(a);
      set.transition_names.push_back(name);
      transition_named = transition_named || !name.empty();
      return static_cast<int>(set.transitions.size()) - 1;
    };
    for (const ParsedHmm& hmm : hmms_) {
      HmmModelSet::Model model;
      model.name = hmm.name;
      for (size_t j = 0; j < hmm.state_macros.size(); ++j) {
        const std::string& macro = hmm.state_macros[j];
        if (macro.empty()) {
          model.state_ids.push_back(add_state(hmm.inline_states[j], ""));
        } else {
          auto it = state_ids.find(macro);
          if (it == state_ids.end()) it = state_ids.emplace(macro, add_state(state_macros_.at(macro), macro)).first;
          model.state_ids.push_back(it->second);
        }
      }
      if (hmm.transition_macro.empty()) {
        model.transition_id = add_transition(hmm.inline_transition, "");
      } else {
        auto it = transition_ids.find(hmm.transition_macro);
        if (it == transition_ids.end()) {
          it = transition_ids
                   .emplace(hmm.transition_macro,
                            add_transition(transition_macros_.at(hmm.transition_macro).first, hmm.transition_macro))
                   .first;
        }
        model.transition_id = it->second;
      }
      set.models.push_back(std::move(model));
    }
    for (const std::string& name : state_macro_order_) {
      if (state_ids.count(name) == 0) add_state(state_macros_.at(name), name);
    }
    for (const std::string& name : transition_macro_order_) {
      if (transition_ids.count(name) == 0) add_transition(transition_macros_.at(name).first, name);
    }
    if (!named) set.state_names.clear();
    if (!transition_named) set.transition_names.clear();
    try {
      set.Check();
    } catch (const Error& e) {
      throw Error(StrCat(scanner_.name(), ": ", e.what()));
    }
    return set;
  }

  Scanner scanner_;
  MmfReadOptions options_;
  std::optional<int> vector_size_;
  std::vector<int> stream_widths_;
  uint16_t parameter_kind_ = kHtkUser;
  std::map<std::string, Eigen::VectorXd> mean_macros_;
  int64_t longest_macro_vector_ = 0;  // the longest ~u or ~v vector so far
  std::map<std::string, Eigen::VectorXd> variance_macros_;
  std::map<std::string, StreamPdf> mixpdf_macros_;
  std::map<std::string, DiagonalGaussian> state_macros_;
  std::vector<std::string> state_macro_order_;
  std::map<std::string, std::pair<Eigen::MatrixXd, int>> transition_macros_;
  std::vector<std::string> transition_macro_order_;
  std::vector<ParsedHmm> hmms_;
};

// ---------------------------------------------------------------------------
// Writing.

void AppendVector(const std::string& keyword, const Eigen::VectorXd& v, int64_t begin, int64_t size, std::string* out) {
  *out += StrCat("<", keyword, "> ", size, "\n");
  for (int64_t i = 0; i < size; ++i) *out += " " + FormatDouble(v[begin + i]);
  *out += "\n";
}

void AppendState(const HmmModelSet& set, const DiagonalGaussian& g, std::string* out) {
  const bool many = set.stream_widths.size() > 1;
  int64_t offset = 0;
  for (size_t s = 0; s < set.stream_widths.size(); ++s) {
    const int64_t width = set.stream_widths[s];
    if (many) *out += StrCat("<STREAM> ", s + 1, "\n");
    AppendVector("MEAN", g.mean, offset, width, out);
    AppendVector("VARIANCE", g.variance, offset, width, out);
    double gconst = 0.0;
    for (int64_t d = offset; d < offset + width; ++d) gconst += std::log(kTwoPi * g.variance[d]);
    *out += "<GCONST> " + FormatDouble(gconst) + "\n";
    offset += width;
  }
}

void AppendTransP(const Eigen::MatrixXd& a, std::string* out) {
  *out += StrCat("<TRANSP> ", a.rows(), "\n");
  for (int64_t i = 0; i < a.rows(); ++i) {
    for (int64_t j = 0; j < a.cols(); ++j) *out += " " + FormatDouble(a(i, j));
    *out += "\n";
  }
}

// Macro names for the pool entries written as macros ("" for inline ones).
std::vector<std::string> MacroNames(const std::vector<std::string>& names, const std::vector<int>& use_counts,
                                    const std::string& prefix) {
  std::set<std::string> taken(names.begin(), names.end());
  std::vector<std::string> result(use_counts.size());
  for (size_t i = 0; i < use_counts.size(); ++i) {
    const std::string name = i < names.size() ? names[i] : std::string();
    if (!name.empty()) {
      result[i] = name;
    } else if (use_counts[i] != 1) {
      std::string generated = StrCat(prefix, i);
      while (taken.count(generated) != 0) generated += "_";
      taken.insert(generated);
      result[i] = generated;
    }
  }
  return result;
}

std::string QuotedName(const std::string& name) {
  std::string out = "\"";
  for (const char c : name) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

HmmModelSet ParseHtkMmf(std::string_view text, const std::string& name_for_errors, const MmfReadOptions& options) {
  MmfParser parser(text, name_for_errors, options);
  return parser.Parse();
}

HmmModelSet ReadHtkMmf(const std::filesystem::path& path, const MmfReadOptions& options) {
  return ParseHtkMmf(ReadFile(path), path.string(), options);
}

std::string FormatHtkMmf(const HmmModelSet& set) {
  set.Check();
  std::vector<int> state_uses(set.states.size(), 0);
  std::vector<int> transition_uses(set.transitions.size(), 0);
  for (const HmmModelSet::Model& m : set.models) {
    for (const int id : m.state_ids) ++state_uses[static_cast<size_t>(id)];
    ++transition_uses[static_cast<size_t>(m.transition_id)];
  }
  const std::vector<std::string> state_macros = MacroNames(set.state_names, state_uses, "state");
  const std::vector<std::string> transition_macros = MacroNames(set.transition_names, transition_uses, "trans");

  std::string out = "~o\n<STREAMINFO> " + StrCat(set.stream_widths.size());
  for (const int w : set.stream_widths) out += StrCat(" ", w);
  out += StrCat("\n<VECSIZE> ", set.vector_size, " <NULLD> <", FormatHtkParmKind(set.parameter_kind), "> <DIAGC>\n");
  for (size_t i = 0; i < set.states.size(); ++i) {
    if (state_macros[i].empty()) continue;
    out += "~s " + QuotedName(state_macros[i]) + "\n";
    AppendState(set, set.states[i], &out);
  }
  for (size_t i = 0; i < set.transitions.size(); ++i) {
    if (transition_macros[i].empty()) continue;
    out += "~t " + QuotedName(transition_macros[i]) + "\n";
    AppendTransP(set.transitions[i], &out);
  }
  for (const HmmModelSet::Model& m : set.models) {
    out += "~h " + QuotedName(m.name) + "\n<BEGINHMM>\n";
    out += StrCat("<NUMSTATES> ", m.num_states() + 2, "\n");
    for (int j = 0; j < m.num_states(); ++j) {
      const size_t id = static_cast<size_t>(m.state_ids[static_cast<size_t>(j)]);
      out += StrCat("<STATE> ", j + 2, "\n");
      if (state_macros[id].empty()) {
        AppendState(set, set.states[id], &out);
      } else {
        out += "~s " + QuotedName(state_macros[id]) + "\n";
      }
    }
    const size_t t = static_cast<size_t>(m.transition_id);
    if (transition_macros[t].empty()) {
      AppendTransP(set.transitions[t], &out);
    } else {
      out += "~t " + QuotedName(transition_macros[t]) + "\n";
    }
    out += "<ENDHMM>\n";
  }
  return out;
}

void WriteHtkMmf(const HmmModelSet& set, const std::filesystem::path& path) {
  WriteFileAtomically(path, FormatHtkMmf(set));
}

HmmModelSet MakeDurationModelSet(const HmmModelSet& set) {
  HmmModelSet durations;
  int num_states = 0;
  for (const HmmModelSet::Model& m : set.models) {
    if (m.durations.empty()) continue;
    if (num_states == 0) num_states = m.num_states();
    if (m.num_states() != num_states) {
      throw Error(StrCat("duration MMF: model ", Quote(m.name), " has ", m.num_states(),
                         " states with durations, the first such model ", num_states,
                         "; expected the same number for every model (one <VECSIZE>)"));
    }
    DiagonalGaussian g;
    g.mean.resize(num_states);
    g.variance.resize(num_states);
    for (int j = 0; j < num_states; ++j) {
      g.mean[j] = m.durations[static_cast<size_t>(j)].mean_frames;
      g.variance[j] = m.durations[static_cast<size_t>(j)].variance_frames;
    }
    HmmModelSet::Model d;
    d.name = m.name;
    d.state_ids = {static_cast<int>(durations.states.size())};
    d.transition_id = static_cast<int>(durations.transitions.size());
    durations.states.push_back(std::move(g));
    durations.transitions.push_back(LeftToRightTransitions(1, 0.0));
    durations.models.push_back(std::move(d));
  }
  if (durations.models.empty()) throw Error("duration MMF: no model has durations");
  durations.vector_size = num_states;
  durations.stream_widths.assign(static_cast<size_t>(num_states), 1);
  durations.parameter_kind = kHtkUser;
  durations.Check();
  return durations;
}

void ApplyDurationModelSet(const HmmModelSet& durations, const std::string& name_for_errors, HmmModelSet* set) {
  FACEWORK_CHECK(set != nullptr);
  std::vector<std::pair<int, std::vector<DurationGaussian>>> updates;
  for (const HmmModelSet::Model& d : durations.models) {
    const int index = set->FindIndex(d.name);
    if (index < 0) {
      throw Error(StrCat(name_for_errors, ": duration model ", Quote(d.name), " is not in the model set"));
    }
    const HmmModelSet::Model& m = set->models[static_cast<size_t>(index)];
    if (d.num_states() != 1) {
      throw Error(StrCat(name_for_errors, ": duration model ", Quote(d.name), " has ", d.num_states(),
                         " emitting states, expected 1 (HTS layout: one stream per state)"));
    }
    if (durations.vector_size != m.num_states()) {
      throw Error(StrCat(name_for_errors, ": duration model ", Quote(d.name), " holds ", durations.vector_size,
                         " durations but the model has ", m.num_states(), " states"));
    }
    const DiagonalGaussian& g = durations.states[static_cast<size_t>(d.state_ids[0])];
    std::vector<DurationGaussian> values(static_cast<size_t>(m.num_states()));
    for (int j = 0; j < m.num_states(); ++j) values[static_cast<size_t>(j)] = {g.mean[j], g.variance[j]};
    updates.emplace_back(index, std::move(values));
  }
  for (auto& [index, values] : updates) set->models[static_cast<size_t>(index)].durations = std::move(values);
}

void WriteHtkDurationMmf(const HmmModelSet& set, const std::filesystem::path& path) {
  WriteHtkMmf(MakeDurationModelSet(set), path);
}

void ReadHtkDurationMmf(const std::filesystem::path& path, HmmModelSet* set) {
  ApplyDurationModelSet(ReadHtkMmf(path), path.string(), set);
}

}  // namespace facework
