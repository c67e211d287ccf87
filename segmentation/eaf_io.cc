#include "segmentation/eaf_io.h"

#include <expat.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <type_traits>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "segmentation/text_decoding.h"
#include "segmentation/tier_builder.h"

namespace facework {
namespace {

constexpr int64_t kMaxEafMs = 4294967295;  // xsd:unsignedInt
constexpr const char* kStartProperty = "facework:start_ms";
constexpr const char* kEndProperty = "facework:end_ms";
constexpr size_t kMaxXmlDepth = 32;

// ------------------------------------------------------------------- writing

// Text for XML content or a double-quoted attribute; throws for characters
// XML 1.0 cannot hold.
std::string XmlEscape(const std::string& text, const std::string& what) {
  if (!IsValidUtf8(text)) throw Error(StrCat(what, ": expected valid UTF-8 text, got ", Quote(text)));
  std::string out;
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 && c != '\t' && c != '\n' && c != '\r') {
      throw Error(StrCat(what, ": expected text without control characters (XML cannot hold them), got ", Quote(text)));
    }
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\n':
        out += "&#10;";
        break;
      case '\r':
        out += "&#13;";
        break;
      case '\t':
        out += "&#9;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string MimeType(const std::string& url) {
  const size_t dot = url.find_last_of('.');
  const std::string ext = dot == std::string::npos ? "" : url.substr(dot);
  if (ext == ".wav") return "audio/x-wav";
  if (ext == ".mp4") return "video/mp4";
  if (ext == ".mpg" || ext == ".mpeg") return "video/mpeg";
  return "application/octet-stream";
}

// ------------------------------------------------------------------- reading

struct XmlElement {
  std::string name;
  std::vector<std::pair<std::string, std::string>> attributes;
  std::string text;
  std::vector<XmlElement> children;
  int line = 0;

  const std::string* Attribute(const char* key) const {
    for (const auto& a : attributes) {
      if (a.first == key) return &a.second;
    }
    return nullptr;
  }
};

struct XmlState {
  XML_Parser parser = nullptr;
  XmlElement root;
  std::vector<XmlElement*> stack;
  bool have_root = false;
  int ignored = 0;    // open elements not in the tree
  std::string error;  // set by a handler that stopped the parser
  int error_line = 0;
};

void StopWith(XmlState* state, const std::string& message) {
  if (state->error.empty()) {
    state->error = message;
    state->error_line = static_cast<int>(XML_GetCurrentLineNumber(state->parser));
  }
  XML_StopParser(state->parser, XML_FALSE);
}

void XMLCALL OnStart(void* data, const XML_Char* name, const XML_Char** attributes) {
  auto* state = static_cast<XmlState*>(data);
  // EAF nests 5 deep; a limit keeps hostile input from exhausting the stack
  // when the tree is destroyed.
  if (!state->error.empty() || state->stack.size() >= kMaxXmlDepth) {
    StopWith(state, StrCat("at most ", kMaxXmlDepth, " nested elements, got more"));
    ++state->ignored;  // its end tag must not pop an ancestor
    return;
  }
  XmlElement element;
  element.name = name;
  element.line = static_cast<int>(XML_GetCurrentLineNumber(state->parser));
  for (const XML_Char** a = attributes; a[0] != nullptr; a += 2) element.attributes.emplace_back(a[0], a[1]);
  if (state->stack.empty()) {
    state->root = std::move(element);
    state->have_root = true;
    state->stack.push_back(&state->root);
    return;
  }
  XmlElement* parent = state->stack.back();
  parent->children.push_back(std::move(element));
  state->stack.push_back(&parent->children.back());
}

void XMLCALL OnEnd(void* data, const XML_Char*) {
  auto* state = static_cast<XmlState*>(data);
  if (state->ignored > 0) {
    --state->ignored;
    return;
  }
  if (!state->stack.empty()) state->stack.pop_back();
}

void XMLCALL OnText(void* data, const XML_Char* text, int length) {
  auto* state = static_cast<XmlState*>(data);
  if (!state->stack.empty()) state->stack.back()->text.append(text, static_cast<size_t>(length));
}

void XMLCALL OnDoctype(void* data, const XML_Char*, const XML_Char*, const XML_Char*, int) {
  StopWith(static_cast<XmlState*>(data), "no DOCTYPE declaration (EAF files have none), got one");
}

XmlElement ParseXml(std::string_view bytes, const std::string& name) {
  XmlState state;
  std::unique_ptr<std::remove_pointer_t<XML_Parser>, decltype(&XML_ParserFree)> parser(XML_ParserCreate(nullptr),
                                                                                       &XML_ParserFree);
  if (!parser) throw Error(StrCat(name, ": cannot create an XML parser (out of memory?)"));
  state.parser = parser.get();
  XML_SetUserData(parser.get(), &state);
  XML_SetElementHandler(parser.get(), OnStart, OnEnd);
  XML_SetCharacterDataHandler(parser.get(), OnText);
  XML_SetStartDoctypeDeclHandler(parser.get(), OnDoctype);
  // Feed in chunks: XML_Parse takes an int length.
  constexpr size_t kChunk = 1 << 20;
  size_t pos = 0;
  XML_Status status = XML_STATUS_OK;
  do {
    const size_t n = std::min(kChunk, bytes.size() - pos);
    const bool last = pos + n == bytes.size();
    status = XML_Parse(parser.get(), bytes.data() + pos, static_cast<int>(n), last ? XML_TRUE : XML_FALSE);
    pos += n;
  } while (status == XML_STATUS_OK && pos < bytes.size());
  if (!state.error.empty()) throw Error(StrCat(name, ":", state.error_line, ": expected ", state.error));
  if (status != XML_STATUS_OK) {
    const int line = static_cast<int>(XML_GetCurrentLineNumber(parser.get()));
    throw Error(StrCat(name, ":", line,
                       ": expected well-formed XML, got an error: ", XML_ErrorString(XML_GetErrorCode(parser.get()))));
  }
  if (!state.have_root) throw Error(StrCat(name, ":1: expected an XML document, got none"));
  return std::move(state.root);
}

class EafReader {
 public:
  EafReader(const XmlElement& root, const std::string& name) : root_(root), name_(name) {}

  TierDocument Read() {
    if (root_.name != "ANNOTATION_DOCUMENT") {
      Fail(root_.line, "the root element ANNOTATION_DOCUMENT of an EAF file", StrCat("<", root_.name, ">"));
    }
    std::optional<int64_t> start_ms;
    std::optional<int64_t> end_ms;
    int range_line = root_.line;
    bool have_time_order = false;
    for (const XmlElement& e : root_.children) {
      if (e.name == "HEADER") {
        const std::string* units = e.Attribute("TIME_UNITS");
        if (units && *units != "milliseconds") {
          Fail(e.line, "TIME_UNITS=\"milliseconds\"", StrCat(Quote(*units), ", which is not supported"));
        }
        for (const XmlElement& p : e.children) {
          const std::string* key = p.Attribute("NAME");
          if (p.name != "PROPERTY" || !key) continue;
          if (*key == kStartProperty) start_ms = Ms(p.text, p.line, kStartProperty);
          if (*key == kEndProperty) end_ms = Ms(p.text, p.line, kEndProperty);
          range_line = p.line;
        }
      } else if (e.name == "TIME_ORDER") {
        have_time_order = true;
        ReadTimeOrder(e);
      }
    }
    if (!have_time_order) Fail(root_.line, "a TIME_ORDER element in ANNOTATION_DOCUMENT", "none");
    for (const XmlElement& e : root_.children) {
      if (e.name == "TIER") ReadTier(e);
    }
    TierBuilder builder(name_);
    double latest = 0;
    for (size_t t = 0; t < tiers_.size(); ++t) {
      const TierInfo& tier = tiers_[t];
      builder.DeclareTier(tier.id, true, tier.line, true);
      std::vector<Span> spans;
      for (const size_t a : tier.annotations) spans.push_back(AnnotationSpan(a, 0));
      std::stable_sort(spans.begin(), spans.end(), [](const Span& x, const Span& y) { return x.start_s < y.start_s; });
      for (size_t i = 0; i < spans.size(); ++i) {
        const Span& s = spans[i];
        const Annotation& a = annotations_[s.annotation];
        if (!(s.end_s > s.start_s)) {
          Fail(a.line, StrCat("annotation ", Quote(a.id), " to end after it starts (", FormatMs(s.start_s), ")"),
               StrCat(FormatMs(s.end_s), s.end_s < s.start_s ? " (a negative duration)" : " (a zero duration)"));
        }
        if (i > 0 && s.start_s < spans[i - 1].end_s) {
          Fail(a.line,
               StrCat("annotation ", Quote(a.id), " to start at or after the end of annotation ",
                      Quote(annotations_[spans[i - 1].annotation].id), " (", FormatMs(spans[i - 1].end_s), ") on tier ",
                      Quote(tier.id)),
               StrCat(FormatMs(s.start_s), " (overlapping annotations)"));
        }
        if (i > 0 && s.start_s > spans[i - 1].end_s)
          builder.AddInterval(tier.id, spans[i - 1].end_s, s.start_s, "", a.line);
        builder.AddInterval(tier.id, s.start_s, s.end_s, a.value, a.line);
        latest = std::max(latest, s.end_s);
      }
    }
    std::optional<std::pair<double, double>> range;
    if (start_ms || end_ms) {
      range = std::make_pair(start_ms ? static_cast<double>(*start_ms) / 1000.0 : 0.0,
                             end_ms ? static_cast<double>(*end_ms) / 1000.0 : latest);
    } else {
      range = std::make_pair(0.0, latest);
    }
    return builder.Build(range, range_line);
  }

 private:
  struct Slot {
    std::string id;
    std::optional<int64_t> ms;
    int line = 0;
  };
  struct Annotation {
    std::string id;
    std::string value;
    int line = 0;
    size_t tier = 0;
    bool alignable = true;
    size_t slot1 = 0, slot2 = 0;                    // alignable
    std::string parent;                             // ref
    std::string previous;                           // ref
    std::optional<std::pair<double, double>> span;  // resolved [s]
    bool resolving = false;
  };
  struct TierInfo {
    std::string id;
    int line = 0;
    std::vector<size_t> annotations;
    std::map<size_t, double> slot_time_s;  // slot index -> time, after interpolation
  };
  struct Span {
    size_t annotation;
    double start_s, end_s;
  };

  [[noreturn]] void Fail(int line, const std::string& expected, const std::string& got) const {
    throw Error(StrCat(name_, ":", line, ": expected ", expected, ", got ", got));
  }

  static std::string FormatMs(double seconds) { return StrCat(FormatDouble(seconds * 1000.0), " ms"); }

  int64_t Ms(std::string_view text, int line, const char* what) const {
    text = Trim(text);
    int64_t value = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (text.empty() || ec != std::errc() || end != text.data() + text.size() || value < 0 || value > kMaxEafMs) {
      Fail(line, StrCat(what, " as a whole number of milliseconds from 0 to ", kMaxEafMs), Quote(text, 40));
    }
    return value;
  }

  const std::string& Required(const XmlElement& e, const char* key) const {
    const std::string* value = e.Attribute(key);
    if (!value) Fail(e.line, StrCat("an attribute ", key, " on <", e.name, ">"), "none");
    return *value;
  }

  void ReadTimeOrder(const XmlElement& order) {
    for (const XmlElement& e : order.children) {
      if (e.name != "TIME_SLOT") continue;
      Slot slot;
      slot.id = Required(e, "TIME_SLOT_ID");
      slot.line = e.line;
      if (const std::string* value = e.Attribute("TIME_VALUE")) slot.ms = Ms(*value, e.line, "TIME_VALUE");
      if (!slot_index_.emplace(slot.id, slots_.size()).second) {
        Fail(e.line, "each TIME_SLOT_ID once", StrCat(Quote(slot.id), " again"));
      }
      slots_.push_back(std::move(slot));
    }
  }

  size_t SlotRef(const XmlElement& e, const char* key) const {
    const std::string& id = Required(e, key);
    const auto it = slot_index_.find(id);
    if (it == slot_index_.end()) Fail(e.line, StrCat(key, " naming a TIME_SLOT of TIME_ORDER"), Quote(id));
    return it->second;
  }

  static std::string Value(const XmlElement& e) {
    for (const XmlElement& c : e.children) {
      if (c.name == "ANNOTATION_VALUE") return c.text;
    }
    return "";
  }

  void ReadTier(const XmlElement& e) {
    TierInfo tier;
    tier.id = Required(e, "TIER_ID");
    tier.line = e.line;
    for (const TierInfo& other : tiers_) {
      if (other.id == tier.id) Fail(e.line, "each TIER_ID once", StrCat(Quote(tier.id), " again"));
    }
    const size_t t = tiers_.size();
    for (const XmlElement& wrapper : e.children) {
      if (wrapper.name != "ANNOTATION") continue;
      for (const XmlElement& a : wrapper.children) {
        Annotation annotation;
        annotation.tier = t;
        annotation.line = a.line;
        if (a.name == "ALIGNABLE_ANNOTATION") {
          annotation.slot1 = SlotRef(a, "TIME_SLOT_REF1");
          annotation.slot2 = SlotRef(a, "TIME_SLOT_REF2");
        } else if (a.name == "REF_ANNOTATION") {
          annotation.alignable = false;
          annotation.parent = Required(a, "ANNOTATION_REF");
          if (const std::string* previous = a.Attribute("PREVIOUS_ANNOTATION")) annotation.previous = *previous;
        } else {
          continue;
        }
        annotation.id = Required(a, "ANNOTATION_ID");
        annotation.value = Value(a);
        if (!annotation_index_.emplace(annotation.id, annotations_.size()).second) {
          Fail(a.line, "each ANNOTATION_ID once", StrCat(Quote(annotation.id), " again"));
        }
        tier.annotations.push_back(annotations_.size());
        annotations_.push_back(std::move(annotation));
      }
    }
    tiers_.push_back(std::move(tier));
    InterpolateSlots(&tiers_.back());
  }

  // Gives every slot of the tier a time: aligned slots their value,
  // unaligned ones evenly spaced between the tier's aligned neighbours.
  void InterpolateSlots(TierInfo* tier) {
    std::set<size_t> used;
    for (const size_t a : tier->annotations) {
      if (!annotations_[a].alignable) continue;
      used.insert(annotations_[a].slot1);
      used.insert(annotations_[a].slot2);
    }
    const std::vector<size_t> order(used.begin(), used.end());  // TIME_ORDER order
    std::optional<size_t> previous_aligned;
    for (size_t i = 0; i < order.size(); ++i) {
      const Slot& slot = slots_[order[i]];
      if (slot.ms) {
        tier->slot_time_s[order[i]] = static_cast<double>(*slot.ms) / 1000.0;
        previous_aligned = i;
        continue;
      }
      size_t next = i + 1;
      while (next < order.size() && !slots_[order[next]].ms) ++next;
      if (!previous_aligned || next >= order.size()) {
        Fail(slot.line,
             StrCat("an aligned time slot (with a TIME_VALUE) ", previous_aligned ? "after" : "before",
                    " the unaligned slot ", Quote(slot.id), " on tier ", Quote(tier->id), ", to interpolate its time"),
             "none");
      }
      // Slots previous_aligned < i..next-1 < next share the span evenly.
      const double t0 = static_cast<double>(*slots_[order[*previous_aligned]].ms) / 1000.0;
      const double t1 = static_cast<double>(*slots_[order[next]].ms) / 1000.0;
      const double k = static_cast<double>(next - *previous_aligned);
      for (size_t j = i; j < next; ++j) {
        tier->slot_time_s[order[j]] = t0 + (t1 - t0) * static_cast<double>(j - *previous_aligned) / k;
      }
      i = next - 1;
    }
  }

  Span AnnotationSpan(size_t index, int depth) {
    Annotation& a = annotations_[index];
    if (!a.span) {
      if (a.resolving || depth > 100) {
        Fail(a.line, StrCat("REF_ANNOTATION chains that end at an ALIGNABLE_ANNOTATION"),
             StrCat("a cycle through ", Quote(a.id)));
      }
      if (a.alignable) {
        const TierInfo& tier = tiers_[a.tier];
        a.span = std::make_pair(tier.slot_time_s.at(a.slot1), tier.slot_time_s.at(a.slot2));
      } else {
        const auto parent = annotation_index_.find(a.parent);
        if (parent == annotation_index_.end()) {
          Fail(a.line, "ANNOTATION_REF naming an annotation of the file", Quote(a.parent));
        }
        a.resolving = true;
        const Span p = AnnotationSpan(parent->second, depth + 1);
        annotations_[index].resolving = false;
        // The annotations of this tier that subdivide the same parent.
        std::vector<size_t> siblings;
        for (const size_t s : tiers_[annotations_[index].tier].annotations) {
          if (!annotations_[s].alignable && annotations_[s].parent == annotations_[index].parent) siblings.push_back(s);
        }
        const std::vector<size_t> ordered = ChainOrder(siblings);
        const double k = static_cast<double>(ordered.size());
        for (size_t j = 0; j < ordered.size(); ++j) {
          annotations_[ordered[j]].span = std::make_pair(
              p.start_s + (p.end_s - p.start_s) * static_cast<double>(j) / k,
              j + 1 == ordered.size() ? p.end_s : p.start_s + (p.end_s - p.start_s) * static_cast<double>(j + 1) / k);
        }
      }
    }
    const Annotation& done = annotations_[index];
    return Span{index, done.span->first, done.span->second};
  }

  // Siblings in PREVIOUS_ANNOTATION order when the chain covers them all,
  // else in file order.
  std::vector<size_t> ChainOrder(const std::vector<size_t>& siblings) const {
    std::vector<size_t> chain;
    std::set<std::string> ids;
    for (const size_t s : siblings) ids.insert(annotations_[s].id);
    std::optional<size_t> current;
    for (const size_t s : siblings) {
      if (annotations_[s].previous.empty() || !ids.count(annotations_[s].previous)) {
        if (current) return siblings;  // two heads
        current = s;
      }
    }
    while (current && chain.size() <= siblings.size()) {
      chain.push_back(*current);
      std::optional<size_t> next;
      for (const size_t s : siblings) {
        if (annotations_[s].previous == annotations_[*current].id) next = s;
      }
      current = next;
    }
    return chain.size() == siblings.size() ? chain : siblings;
  }

  const XmlElement& root_;
  const std::string& name_;
  std::vector<Slot> slots_;
  std::map<std::string, size_t> slot_index_;
  std::vector<Annotation> annotations_;
  std::map<std::string, size_t> annotation_index_;
  std::vector<TierInfo> tiers_;
};

}  // namespace

int64_t SecondsToEafMs(double seconds) {
  const double ms = seconds * 1000.0;
  if (!(ms > -0.5 && ms < static_cast<double>(kMaxEafMs) + 0.5)) {
    throw Error(StrCat("cannot convert ", FormatDouble(seconds), " s to EAF milliseconds: expected a time from 0 to ",
                       kMaxEafMs / 1000, " s"));
  }
  return static_cast<int64_t>(std::llround(ms));
}

std::string FormatEaf(const TierDocument& doc, const EafWriteOptions& options) {
  doc.Check();
  std::string slots;
  std::string tiers;
  struct SlotValue {
    int64_t ms;
    size_t id;
  };
  std::vector<SlotValue> slot_values;
  size_t annotation_id = 0;
  for (size_t t = 0; t < doc.num_tiers(); ++t) {
    const std::string where = StrCat("tier ", Quote(doc.TierName(t)));
    if (!doc.IsIntervalTier(t)) {
      throw Error(StrCat(where,
                         ": expected interval tiers only for EAF (ELAN has no point annotations), got a "
                         "point tier"));
    }
    const IntervalTier& tier = doc.interval_tier(t);
    tiers += StrCat("    <TIER LINGUISTIC_TYPE_REF=\"default-lt\" TIER_ID=\"", XmlEscape(tier.name(), where), "\"");
    std::string body;
    size_t previous_end_slot = 0;  // 0: none (slot ids start at 1)
    int64_t previous_end_ms = -1;
    for (size_t i = 0; i < tier.size(); ++i) {
      const Interval& x = tier[i];
      const std::string what = StrCat(where, ": interval ", i + 1);
      if (options.skip_empty_labels && x.label.empty()) {
        previous_end_slot = 0;
        continue;
      }
      int64_t start_ms = 0;
      int64_t end_ms = 0;
      try {
        start_ms = SecondsToEafMs(x.start_s);
        end_ms = SecondsToEafMs(x.end_s);
      } catch (const Error& e) {
        throw Error(StrCat(what, ": ", e.what()));
      }
      if (end_ms <= start_ms) {
        throw Error(StrCat(what, ": expected a duration of at least 1 ms after rounding to EAF milliseconds, got ",
                           FormatDouble(x.duration_s()), " s"));
      }
      size_t start_slot = 0;
      if (previous_end_slot != 0 && previous_end_ms == start_ms) {
        start_slot = previous_end_slot;
      } else {
        start_slot = slot_values.size() + 1;
        slot_values.push_back(SlotValue{start_ms, start_slot});
      }
      const size_t end_slot = slot_values.size() + 1;
      slot_values.push_back(SlotValue{end_ms, end_slot});
      previous_end_slot = end_slot;
      previous_end_ms = end_ms;
      body += StrCat("        <ANNOTATION>\n            <ALIGNABLE_ANNOTATION ANNOTATION_ID=\"a", ++annotation_id,
                     "\" TIME_SLOT_REF1=\"ts", start_slot, "\" TIME_SLOT_REF2=\"ts", end_slot,
                     "\">\n                <ANNOTATION_VALUE>", XmlEscape(x.label, what),
                     "</ANNOTATION_VALUE>\n            </ALIGNABLE_ANNOTATION>\n        </ANNOTATION>\n");
    }
    tiers += body.empty() ? "/>\n" : ">\n" + body + "    </TIER>\n";
  }
  // ELAN keeps TIME_ORDER sorted by time.
  std::stable_sort(slot_values.begin(), slot_values.end(),
                   [](const SlotValue& a, const SlotValue& b) { return a.ms < b.ms; });
  for (const SlotValue& s : slot_values) {
    slots += StrCat("        <TIME_SLOT TIME_SLOT_ID=\"ts", s.id, "\" TIME_VALUE=\"", s.ms, "\"/>\n");
  }
  int64_t start_ms = 0;
  int64_t end_ms = 0;
  try {
    start_ms = SecondsToEafMs(doc.start_s());
    end_ms = SecondsToEafMs(doc.end_s());
  } catch (const Error& e) {
    throw Error(StrCat("tier document range: ", e.what()));
  }
  std::string out = StrCat("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<ANNOTATION_DOCUMENT AUTHOR=\"",
                           XmlEscape(options.author, "EAF author"), "\" DATE=\"", XmlEscape(options.date, "EAF date"),
                           "\" FORMAT=\"3.0\" VERSION=\"3.0\" xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
                           "xsi:noNamespaceSchemaLocation=\"http://www.mpi.nl/tools/elan/EAFv3.0.xsd\">\n"
                           "    <HEADER MEDIA_FILE=\"\" TIME_UNITS=\"milliseconds\">\n");
  if (!options.media_url.empty()) {
    out += StrCat("        <MEDIA_DESCRIPTOR MEDIA_URL=\"", XmlEscape(options.media_url, "EAF media URL"),
                  "\" MIME_TYPE=\"", MimeType(options.media_url), "\"/>\n");
  }
  out += StrCat("        <PROPERTY NAME=\"", kStartProperty, "\">", start_ms, "</PROPERTY>\n",
                "        <PROPERTY NAME=\"", kEndProperty, "\">", end_ms, "</PROPERTY>\n",
                "        <PROPERTY NAME=\"lastUsedAnnotationId\">", annotation_id, "</PROPERTY>\n    </HEADER>\n");
  out += slot_values.empty() ? "    <TIME_ORDER/>\n" : "    <TIME_ORDER>\n" + slots + "    </TIME_ORDER>\n";
  out += tiers;
  out +=
      "    <LINGUISTIC_TYPE GRAPHIC_REFERENCES=\"false\" LINGUISTIC_TYPE_ID=\"default-lt\" TIME_ALIGNABLE=\"true\"/>\n"
      "    <CONSTRAINT DESCRIPTION=\"Time subdivision of parent annotation's time interval, no time gaps allowed "
      "within this interval\" STEREOTYPE=\"Time_Subdivision\"/>\n"
      "    <CONSTRAINT DESCRIPTION=\"Symbolic subdivision of a parent annotation. Annotations refering to the same "
      "parent are ordered\" STEREOTYPE=\"Symbolic_Subdivision\"/>\n"
      "    <CONSTRAINT DESCRIPTION=\"1-1 association with a parent annotation\" "
      "STEREOTYPE=\"Symbolic_Association\"/>\n"
      "    <CONSTRAINT DESCRIPTION=\"Time alignable annotations within the parent annotation's time interval, gaps "
      "are allowed\" STEREOTYPE=\"Included_In\"/>\n"
      "</ANNOTATION_DOCUMENT>\n";
  return out;
}

void WriteEaf(const TierDocument& doc, const std::filesystem::path& path, const EafWriteOptions& options) {
  const std::string text = FormatEaf(doc, options);
  WriteFileAtomically(path, text);
}

TierDocument ParseEaf(std::string_view bytes, const std::string& name_for_errors) {
  const XmlElement root = ParseXml(bytes, name_for_errors);
  return EafReader(root, name_for_errors).Read();
}

TierDocument ReadEaf(const std::filesystem::path& path) { return ParseEaf(ReadFile(path), path.string()); }

}  // namespace facework
