#include "fitting/candide_model.h"

#include <array>
#include <charconv>
#include <climits>
#include <cmath>
#include <map>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "segmentation/text_decoding.h"

namespace facework {
namespace {

// The sections of a .wfm file, in the order Appendix D gives them.
enum class Section {
  kVertexList,
  kFaceList,
  kAnimationUnits,
  kShapeUnits,
  kAnimationParameters,
  kShapeParameters,
  kTexture,
  kGlobalMotion,
  kEndOfFile,
};
constexpr int kNumSections = 9;
constexpr std::array<const char*, kNumSections> kSectionHeaders = {
    "VERTEX LIST:",      "FACE LIST:", "ANIMATION UNITS LIST:", "SHAPE UNITS LIST:", "ANIMATION PARAMETERS:",
    "SHAPE PARAMETERS:", "TEXTURE:",   "GLOBAL MOTION:",        "END OF FILE"};

std::string HeaderText(Section section) { return StrCat("\"# ", kSectionHeaders[static_cast<int>(section)], "\""); }

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; }

std::vector<std::string_view> Fields(std::string_view text) {
  std::vector<std::string_view> fields;
  size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && IsBlank(text[i])) ++i;
    const size_t start = i;
    while (i < text.size() && !IsBlank(text[i])) ++i;
    if (i > start) fields.push_back(text.substr(start, i - start));
  }
  return fields;
}

bool EqualsIgnoringCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    const auto lower = [](char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; };
    if (lower(a[i]) != lower(b[i])) return false;
  }
  return true;
}

bool ParseNumber(std::string_view token, double* value) {
  const char* end = token.data() + token.size();
  const auto result = std::from_chars(token.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end && std::isfinite(*value);
}

bool ParseInteger(std::string_view token, long* value) {
  const char* end = token.data() + token.size();
  const auto result = std::from_chars(token.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end;
}

// A unit name for the model: comment text with white space runs collapsed,
// decoded from Latin-1 when it is not UTF-8 (the original CANDIDE files were
// written on Latin-1 systems; CANDIDE-3.1.6's header shows the damage).
std::string CommentText(std::string_view comment) {
  const std::string text = Join(Fields(comment), " ");
  if (IsValidUtf8(text)) return text;
  std::string utf8;
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x80) {
      utf8 += c;
    } else {
      utf8 += static_cast<char>(0xC0 | (byte >> 6));
      utf8 += static_cast<char>(0x80 | (byte & 0x3F));
    }
  }
  return utf8;
}

struct Line {
  int number = 0;
  std::string_view text;  // trimmed, without the line end
};

class WfmParser {
 public:
  WfmParser(std::string_view text, const std::string& name) : name_(name) {
    int number = 0;
    size_t start = 0;
    while (start < text.size()) {
      size_t end = text.find('\n', start);
      if (end == std::string_view::npos) end = text.size();
      lines_.push_back({++number, Trim(text.substr(start, end - start))});
      start = end + 1;
    }
  }

  CandideModel Parse() {
    std::array<int, kNumSections> seen_at{};  // header line, 0 if not seen
    int last = -1;
    while (pos_ < lines_.size()) {
      const Line& line = lines_[pos_];
      if (line.text.empty()) {
        ++pos_;
        continue;
      }
      if (!IsComment(line)) {
        Fail(line.number, StrCat("expected a comment or a section header such as ", HeaderText(Section::kVertexList),
                                 ", got the data line ", Quote(line.text), " (is a count above too small?)"));
      }
      ++pos_;
      const std::optional<Section> section = HeaderOf(line);
      if (!section) continue;  // a free comment
      if (*section == Section::kEndOfFile) break;
      const int index = static_cast<int>(*section);
      if (seen_at[index]) {
        Fail(line.number, StrCat("second ", HeaderText(*section), " section (the first is at line ", seen_at[index],
                                 "); expected each section at most once"));
      }
      if (index < last) {
        Fail(line.number, StrCat(HeaderText(*section), " after ", HeaderText(static_cast<Section>(last)),
                                 "; expected the sections in the order of Ahlberg's Appendix D"));
      }
      if (*section != Section::kVertexList && !seen_at[0]) {
        Fail(line.number, StrCat(HeaderText(*section), " before any ", HeaderText(Section::kVertexList),
                                 "; expected the vertex list first"));
      }
      seen_at[index] = line.number;
      last = index;
      ParseSection(*section, line.number);
    }
    if (!seen_at[static_cast<int>(Section::kVertexList)]) {
      throw Error(StrCat(name_, ": no ", HeaderText(Section::kVertexList),
                         " section (expected a CANDIDE .wfm wireframe file)"));
    }
    if (!seen_at[static_cast<int>(Section::kFaceList)]) {
      throw Error(StrCat(name_, ": no ", HeaderText(Section::kFaceList), " section (expected the triangles)"));
    }
    // Files without parameter sections store all-zero weights.
    if (model_.animation_parameters.size() != model_.num_animation_units()) {
      model_.animation_parameters = Eigen::VectorXd::Zero(model_.num_animation_units());
    }
    if (model_.shape_parameters.size() != model_.num_shape_units()) {
      model_.shape_parameters = Eigen::VectorXd::Zero(model_.num_shape_units());
    }
    model_.Check(name_);
    return std::move(model_);
  }

 private:
  [[noreturn]] void Fail(int line_number, const std::string& what) const {
    throw Error(StrCat(name_, ":", line_number, ": ", what));
  }

  static bool IsComment(const Line& line) { return !line.text.empty() && line.text[0] == '#'; }

  static std::optional<Section> HeaderOf(const Line& line) {
    if (!IsComment(line)) return std::nullopt;
    const std::string_view text = Trim(line.text.substr(1));
    for (int i = 0; i < kNumSections; ++i) {
      if (EqualsIgnoringCase(text, kSectionHeaders[i])) return static_cast<Section>(i);
    }
    return std::nullopt;
  }

  // Where a block stopped early: the line, or the end of the file.
  std::string Here() const {
    return pos_ < lines_.size() ? Quote(lines_[pos_].text) : std::string("the end of the file");
  }
  int HereLine() const { return pos_ < lines_.size() ? lines_[pos_].number : static_cast<int>(lines_.size()); }

  void SkipBlank() {
    while (pos_ < lines_.size() && lines_[pos_].text.empty()) ++pos_;
  }

  // The count that opens a section, after any optional comments.
  int ReadSectionCount(Section section, int header_line, const std::string& what) {
    while (pos_ < lines_.size() &&
           (lines_[pos_].text.empty() || (IsComment(lines_[pos_]) && !HeaderOf(lines_[pos_])))) {
      ++pos_;
    }
    if (pos_ >= lines_.size() || IsComment(lines_[pos_])) {
      Fail(HereLine(), StrCat(HeaderText(section), " (line ", header_line, "): expected ", what,
                              " (an integer >= 0), got ", Here()));
    }
    return ReadCountLine(what);
  }

  // Parses the current line as a lone integer count and moves past it.
  int ReadCountLine(const std::string& what) {
    const Line& line = lines_[pos_];
    const std::vector<std::string_view> fields = Fields(line.text);
    long count = 0;
    if (fields.size() != 1 || !ParseInteger(fields[0], &count) || count < 0 || count > INT_MAX) {
      Fail(line.number, StrCat("expected ", what, " (an integer >= 0), got ", Quote(line.text)));
    }
    ++pos_;
    return static_cast<int>(count);
  }

  // The next data line of a counted block, skipping blank lines. A comment,
  // a header or the end of the file here means the block is short.
  const Line& ReadDataLine(const std::string& block, int expected, int got, const std::string& noun) {
    SkipBlank();
    if (pos_ >= lines_.size() || IsComment(lines_[pos_])) {
      Fail(HereLine(), StrCat(block, ": expected ", expected, " ", noun, ", got ", got, " before ", Here()));
    }
    return lines_[pos_++];
  }

  // The fields of a data line, which must number exactly n.
  std::vector<std::string_view> ExpectFields(const Line& line, size_t n, const std::string& what) const {
    std::vector<std::string_view> fields = Fields(line.text);
    if (fields.size() != n) {
      Fail(line.number,
           StrCat("expected ", what, " (", n, " fields), got ", fields.size(), " fields in ", Quote(line.text)));
    }
    return fields;
  }

  double Number(const Line& line, std::string_view field, const std::string& what) const {
    double value = 0;
    if (!ParseNumber(field, &value)) {
      Fail(line.number, StrCat("expected a finite number for ", what, ", got ", Quote(field)));
    }
    return value;
  }

  Eigen::Vector3d Vector3(const Line& line, const std::vector<std::string_view>& fields, size_t first,
                          const std::string& what) const {
    return Eigen::Vector3d(Number(line, fields[first], StrCat("x of ", what)),
                           Number(line, fields[first + 1], StrCat("y of ", what)),
                           Number(line, fields[first + 2], StrCat("z of ", what)));
  }

  // An integer index in [0, size); what names it ("vertex index in face 3").
  int Index(const Line& line, std::string_view field, int size, const std::string& what) const {
    long value = 0;
    if (!ParseInteger(field, &value)) {
      Fail(line.number, StrCat("expected an integer ", what, ", got ", Quote(field)));
    }
    if (value < 0 || value >= size) {
      Fail(line.number, StrCat(what, " is ", value, ", out of range: expected ",
                               size > 0 ? StrCat("0..", size - 1) : std::string("none, the list is empty")));
    }
    return static_cast<int>(value);
  }

  int NumVertices() const { return model_.mesh.num_vertices(); }

  void ParseSection(Section section, int header_line) {
    const std::string block = StrCat(HeaderText(section), " (line ", header_line, ")");
    switch (section) {
      case Section::kVertexList: {
        const int n = ReadSectionCount(section, header_line, "the number of vertices");
        if (n == 0) Fail(lines_[pos_ - 1].number, "expected at least one vertex, got a count of 0");
        for (int i = 0; i < n; ++i) {
          const Line& line = ReadDataLine(block, n, i, "vertex lines");
          const auto fields = ExpectFields(line, 3, StrCat("\"x y z\" of vertex ", i));
          model_.mesh.vertices.push_back(Vector3(line, fields, 0, StrCat("vertex ", i)));
        }
        break;
      }
      case Section::kFaceList: {
        const int n = ReadSectionCount(section, header_line, "the number of faces");
        for (int i = 0; i < n; ++i) {
          const Line& line = ReadDataLine(block, n, i, "face lines");
          const auto fields = ExpectFields(line, 3, StrCat("\"v0 v1 v2\" of face ", i));
          std::array<int, 3> t{};
          for (int k = 0; k < 3; ++k) t[k] = Index(line, fields[k], NumVertices(), StrCat("vertex index in face ", i));
          model_.mesh.triangles.push_back(t);
        }
        break;
      }
      case Section::kAnimationUnits:
        ParseUnits(section, header_line, "animation unit", &model_.animation_units);
        break;
      case Section::kShapeUnits:
        ParseUnits(section, header_line, "shape unit", &model_.shape_units);
        break;
      case Section::kAnimationParameters:
        ParseParameters(section, header_line, "animation unit", model_.num_animation_units(),
                        &model_.animation_parameters);
        break;
      case Section::kShapeParameters:
        ParseParameters(section, header_line, "shape unit", model_.num_shape_units(), &model_.shape_parameters);
        break;
      case Section::kTexture:
        ParseTexture(section, header_line);
        break;
      case Section::kGlobalMotion: {
        const std::array<const char*, 3> what = {"rotation", "scale", "translation"};
        std::array<Eigen::Vector3d*, 3> values = {&model_.global_motion.rotation, &model_.global_motion.scale,
                                                  &model_.global_motion.translation};
        for (int i = 0; i < 3; ++i) {
          const Line& line = ReadDataLine(block, 3, i, "lines (rotation, scale, translation)");
          const auto fields = ExpectFields(line, 3, StrCat("\"x y z\" of the global ", what[i]));
          *values[i] = Vector3(line, fields, 0, StrCat("the global ", what[i]));
        }
        break;
      }
      case Section::kEndOfFile:
        break;
    }
  }

  void ParseUnits(Section section, int header_line, const std::string& kind, std::vector<CandideUnit>* units) {
    const int n = ReadSectionCount(section, header_line, StrCat("the number of ", kind, "s"));
    for (int u = 0; u < n; ++u) {
      // The unit's name and FAP unit are the comment lines before its count.
      CandideUnit unit;
      int num_comments = 0;
      for (SkipBlank(); pos_ < lines_.size() && IsComment(lines_[pos_]); SkipBlank()) {
        if (HeaderOf(lines_[pos_])) break;
        const std::string text = CommentText(lines_[pos_].text.substr(1));
        if (num_comments == 0) unit.name = text;
        if (num_comments == 1) unit.fapu = text;
        ++num_comments;
        ++pos_;
      }
      if (pos_ >= lines_.size() || IsComment(lines_[pos_])) {
        Fail(HereLine(), StrCat(HeaderText(section), " (line ", header_line, "): expected ", n, " ", kind, "s, got ", u,
                                " before ", Here()));
      }
      const std::string label = StrCat(kind, " ", u, unit.name.empty() ? std::string() : " " + Quote(unit.name));
      const int count = ReadCountLine(StrCat("the number of vertices of ", label));
      std::map<int, int> line_of_vertex;
      for (int i = 0; i < count; ++i) {
        const Line& line = ReadDataLine(label, count, i, "displacement lines");
        const auto fields = ExpectFields(line, 4, StrCat("\"vertex dx dy dz\" of ", label));
        CandideDisplacement d;
        d.vertex = Index(line, fields[0], NumVertices(), StrCat("vertex index in ", label));
        d.displacement = Vector3(line, fields, 1, StrCat("the displacement of vertex ", d.vertex));
        const auto [it, inserted] = line_of_vertex.emplace(d.vertex, line.number);
        if (!inserted) {
          Fail(line.number, StrCat(label, " moves vertex ", d.vertex, " twice (first at line ", it->second,
                                   "); expected each vertex once"));
        }
        unit.displacements.push_back(d);
      }
      units->push_back(std::move(unit));
    }
  }

  void ParseParameters(Section section, int header_line, const std::string& kind, int num_units,
                       Eigen::VectorXd* values) {
    const std::string block = StrCat(HeaderText(section), " (line ", header_line, ")");
    const int n = ReadSectionCount(section, header_line, "the number of parameter values");
    *values = Eigen::VectorXd::Zero(num_units);
    std::map<int, int> line_of_unit;
    for (int i = 0; i < n; ++i) {
      const Line& line = ReadDataLine(block, n, i, "parameter lines");
      const auto fields = ExpectFields(line, 2, "\"unit value\"");
      const int unit = Index(line, fields[0], num_units, StrCat(kind, " index"));
      const auto [it, inserted] = line_of_unit.emplace(unit, line.number);
      if (!inserted) {
        Fail(line.number,
             StrCat("a second value for ", kind, " ", unit, " (first at line ", it->second, "); expected one each"));
      }
      (*values)[unit] = Number(line, fields[1], StrCat("the value of ", kind, " ", unit));
    }
  }

  void ParseTexture(Section section, int header_line) {
    const std::string block = StrCat(HeaderText(section), " (line ", header_line, ")");
    // Appendix D writes the loop as "for i = 0 to NoTexCoords", but every other
    // loop there says "to N-1": read n lines, and a short block fails loudly.
    const int n = ReadSectionCount(section, header_line, "the number of texture coordinates");
    if (n == 0) return;
    std::vector<Eigen::Vector2d> uvs(NumVertices(), Eigen::Vector2d::Zero());
    std::map<int, int> line_of_vertex;
    for (int i = 0; i < n; ++i) {
      const Line& line = ReadDataLine(block, n, i, "texture coordinate lines");
      const auto fields = ExpectFields(line, 3, "\"vertex u v\"");
      const int v = Index(line, fields[0], NumVertices(), "vertex index");
      const auto [it, inserted] = line_of_vertex.emplace(v, line.number);
      if (!inserted) {
        Fail(line.number, StrCat("a second texture coordinate for vertex ", v, " (first at line ", it->second,
                                 "); expected one each"));
      }
      uvs[v] = Eigen::Vector2d(Number(line, fields[1], StrCat("u of vertex ", v)),
                               Number(line, fields[2], StrCat("v of vertex ", v)));
    }
    const Line& file_line = ReadDataLine(block, 1, 0, "texture image file name after the coordinates");
    model_.texture_file = std::string(file_line.text);
    model_.mesh.uvs = std::move(uvs);
  }

  const std::string& name_;
  std::vector<Line> lines_;
  size_t pos_ = 0;
  CandideModel model_;
};

std::optional<int> FindUnit(const std::vector<CandideUnit>& units, std::string_view query) {
  for (size_t i = 0; i < units.size(); ++i) {
    const std::string_view name = units[i].name;
    if (name == query ||
        (name.size() > query.size() && name.substr(0, query.size()) == query && name[query.size()] == ' ')) {
      return static_cast<int>(i);
    }
  }
  return std::nullopt;
}

void AddWeighted(const std::vector<CandideUnit>& units, const Eigen::VectorXd& weights, const char* what,
                 std::vector<Eigen::Vector3d>* vertices) {
  if (weights.size() == 0) return;
  FACEWORK_CHECK_MSG(weights.size() == static_cast<Eigen::Index>(units.size()), "expected ", units.size(), " ", what,
                     " weights, got ", weights.size());
  for (size_t i = 0; i < units.size(); ++i) {
    const double w = weights[static_cast<Eigen::Index>(i)];
    if (w == 0) continue;
    for (const CandideDisplacement& d : units[i].displacements) (*vertices)[d.vertex] += w * d.displacement;
  }
}

void CheckUnits(const std::vector<CandideUnit>& units, int num_vertices, const char* kind, const std::string& name) {
  for (size_t u = 0; u < units.size(); ++u) {
    std::set<int> seen;
    for (const CandideDisplacement& d : units[u].displacements) {
      if (d.vertex < 0 || d.vertex >= num_vertices) {
        throw Error(StrCat(name, ": ", kind, " ", u, " ", Quote(units[u].name), " moves vertex ", d.vertex, " of ",
                           num_vertices));
      }
      if (!seen.insert(d.vertex).second) {
        throw Error(StrCat(name, ": ", kind, " ", u, " ", Quote(units[u].name), " moves vertex ", d.vertex, " twice"));
      }
      if (!d.displacement.allFinite()) {
        throw Error(StrCat(name, ": ", kind, " ", u, " ", Quote(units[u].name), ": displacement of vertex ", d.vertex,
                           " is not finite"));
      }
    }
  }
}

}  // namespace

Eigen::Vector3d CandideUnit::DisplacementOf(int vertex) const {
  for (const CandideDisplacement& d : displacements) {
    if (d.vertex == vertex) return d.displacement;
  }
  return Eigen::Vector3d::Zero();
}

std::optional<int> CandideModel::FindAnimationUnit(std::string_view query) const {
  return FindUnit(animation_units, query);
}

std::optional<int> CandideModel::FindShapeUnit(std::string_view query) const { return FindUnit(shape_units, query); }

std::vector<Eigen::Vector3d> CandideModel::Deform(const Eigen::VectorXd& shape_weights,
                                                  const Eigen::VectorXd& animation_weights) const {
  std::vector<Eigen::Vector3d> vertices = mesh.vertices;
  AddWeighted(shape_units, shape_weights, "shape unit", &vertices);
  AddWeighted(animation_units, animation_weights, "animation unit", &vertices);
  return vertices;
}

TriangleMesh CandideModel::DeformedMesh(const Eigen::VectorXd& shape_weights,
                                        const Eigen::VectorXd& animation_weights) const {
  TriangleMesh deformed = mesh;
  deformed.vertices = Deform(shape_weights, animation_weights);
  return deformed;
}

void CandideModel::Check(const std::string& name) const {
  mesh.Check(name);
  CheckUnits(animation_units, mesh.num_vertices(), "animation unit", name);
  CheckUnits(shape_units, mesh.num_vertices(), "shape unit", name);
  if (animation_parameters.size() != num_animation_units() || shape_parameters.size() != num_shape_units()) {
    throw Error(StrCat(name, ": ", animation_parameters.size(), " animation and ", shape_parameters.size(),
                       " shape parameters for ", num_animation_units(), " and ", num_shape_units(), " units"));
  }
  if (!animation_parameters.allFinite() || !shape_parameters.allFinite()) {
    throw Error(StrCat(name, ": a stored parameter is not finite"));
  }
}

CandideModel ReadCandideWfm(const std::filesystem::path& path) {
  return ParseCandideWfm(ReadFile(path), path.string());
}

CandideModel ParseCandideWfm(std::string_view text, const std::string& name) { return WfmParser(text, name).Parse(); }

}  // namespace facework
