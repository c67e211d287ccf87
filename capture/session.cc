#include "capture/session.h"

#include <algorithm>
#include <cstdio>
#include <set>

#include <nlohmann/json.hpp>

#include "capture/board.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "core/strings.h"

namespace facework {
namespace fs = std::filesystem;
namespace {

constexpr char kFormatTag[] = "facework-session";

// Checks that a printf pattern has exactly one integer conversion (%d, %5d, %05d).
bool ValidSequencePattern(const std::string& pattern) {
  int conversions = 0;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') continue;
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      ++i;
      continue;
    }
    size_t j = i + 1;
    while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j]))) ++j;
    if (j >= pattern.size() || pattern[j] != 'd' || j - i > 4) return false;
    ++conversions;
    i = j;
  }
  return conversions == 1;
}

void ExpectFile(const JsonValue& where, const fs::path& dir, const std::string& relative,
                const char* what) {
  const fs::path path = fs::path(relative).is_absolute() ? fs::path(relative) : dir / relative;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    where.Fail(StrCat(what, " ", Quote(relative, 200), " does not exist (looked for ",
                      path.string(), ")"));
  }
}

// Parses {"video": "..."} or {"images": {"pattern", "first", "count"}} members
// of `value`; other members are the caller's business.
MediaSource ParseMediaSource(const JsonValue& value, const fs::path& dir) {
  const bool has_video = value.HasMember("video");
  const bool has_images = value.HasMember("images");
  if (has_video == has_images) {
    value.Fail("expected exactly one of \"video\" (a file) or \"images\" (a sequence)");
  }
  MediaSource source;
  if (has_video) {
    const JsonValue video = value.Member("video");
    source.kind = MediaSource::Kind::kVideo;
    source.path = video.String();
    ExpectFile(video, dir, source.path, "video file");
    return source;
  }
  const JsonValue images = value.Member("images");
  images.ExpectOnlyKeys({"pattern", "first", "count"});
  source.kind = MediaSource::Kind::kImageSequence;
  const JsonValue pattern = images.Member("pattern");
  source.path = pattern.String();
  if (!ValidSequencePattern(source.path)) {
    pattern.Fail(StrCat("expected a file pattern with one integer field such as "
                        "\"frames/%05d.png\", ",
                        pattern.Got()));
  }
  source.first_index = images.FindMember("first") ? images.Member("first").IntegerInRange(0, 1000000000)
                                                   : 0;
  source.num_frames = images.Member("count").IntegerInRange(1, 1000000000);
  ExpectFile(pattern, dir, source.ImagePath(0), "first image");
  ExpectFile(pattern, dir, source.ImagePath(source.num_frames - 1), "last image");
  return source;
}

nlohmann::json MediaSourceToJson(const MediaSource& source) {
  nlohmann::json j = nlohmann::json::object();
  if (source.kind == MediaSource::Kind::kVideo) {
    j["video"] = source.path;
  } else {
    j["images"] = {{"pattern", source.path},
                   {"first", source.first_index},
                   {"count", source.num_frames}};
  }
  return j;
}

void ParseCameras(const JsonValue& root, const fs::path& dir, Session* session) {
  const JsonValue cameras = root.Member("cameras");
  if (cameras.ArraySize() == 0) cameras.Fail("expected at least one camera");
  std::set<std::string> ids;
  for (size_t i = 0; i < cameras.ArraySize(); ++i) {
    const JsonValue c = cameras.Element(i);
    c.ExpectOnlyKeys({"id", "video", "images", "fps", "width", "height", "time_offset_s"});
    SessionCamera camera;
    camera.id = c.Member("id").Identifier();
    if (!ids.insert(camera.id).second) {
      c.Member("id").Fail(StrCat("duplicate camera id ", Quote(camera.id)));
    }
    camera.footage = ParseMediaSource(c, dir);
    camera.fps = c.Member("fps").PositiveNumber();
    if (camera.fps > 10000) c.Member("fps").Fail(StrCat("expected at most 10000 fps, ", c.Member("fps").Got()));
    camera.width = static_cast<int>(c.Member("width").IntegerInRange(16, 16384));
    camera.height = static_cast<int>(c.Member("height").IntegerInRange(16, 16384));
    if (const auto offset = c.FindMember("time_offset_s")) {
      camera.time_offset_s = offset->NumberInRange(-3600, 3600);
    }
    session->cameras.push_back(camera);
  }
}

BoardSpec ParseBoard(const JsonValue& b) {
  b.ExpectOnlyKeys({"type", "squares_x", "squares_y", "square_size_m", "marker_size_m",
                    "dictionary"});
  BoardSpec board;
  const JsonValue type = b.Member("type");
  const std::string t = type.String();
  if (t == "charuco") {
    board.type = BoardSpec::Type::kCharuco;
  } else if (t == "chessboard") {
    board.type = BoardSpec::Type::kChessboard;
  } else {
    type.Fail(StrCat("expected \"charuco\" or \"chessboard\", ", type.Got()));
  }
  board.squares_x = static_cast<int>(b.Member("squares_x").IntegerInRange(3, 100));
  board.squares_y = static_cast<int>(b.Member("squares_y").IntegerInRange(3, 100));
  board.square_size_m = b.Member("square_size_m").NumberInRange(1e-3, 1.0);
  if (board.type == BoardSpec::Type::kCharuco) {
    const JsonValue marker = b.Member("marker_size_m");
    board.marker_size_m = marker.NumberInRange(1e-4, 1.0);
    if (board.marker_size_m >= board.square_size_m) {
      marker.Fail(StrCat("expected a marker smaller than the square (", board.square_size_m,
                         " m), ", marker.Got()));
    }
    const JsonValue dict = b.Member("dictionary");
    board.dictionary = dict.String();
    try {
      CreateCharucoBoard(board);  // the dictionary exists and has enough markers
    } catch (const Error& e) {
      dict.Fail(e.what());
    }
  }
  return board;
}

void ParseCalibration(const JsonValue& root, const fs::path& dir, Session* session) {
  const JsonValue cal = root.Member("calibration");
  cal.ExpectOnlyKeys({"board", "footage", "file"});
  session->calibration.board = ParseBoard(cal.Member("board"));
  const JsonValue footage = cal.Member("footage");
  for (const std::string& id : footage.Keys()) {
    const JsonValue entry = footage.Member(id);
    if (!session->FindCamera(id)) {
      entry.Fail(StrCat("no camera with id ", Quote(id), " in /cameras"));
    }
    entry.ExpectOnlyKeys({"video", "images"});
    session->calibration.footage.emplace_back(id, ParseMediaSource(entry, dir));
  }
  if (const auto file = cal.FindMember("file")) {
    session->calibration.file = file->String();
    ExpectFile(*file, dir, *session->calibration.file, "calibration file");
  }
  if (session->calibration.footage.empty() && !session->calibration.file) {
    cal.Fail("expected board footage for at least one camera, or a calibration \"file\"");
  }
}

void ParseUtterances(const JsonValue& root, const fs::path& dir, Session* session) {
  const auto utterances = root.FindMember("utterances");
  if (!utterances) return;
  std::set<std::string> ids;
  for (size_t i = 0; i < utterances->ArraySize(); ++i) {
    const JsonValue u = utterances->Element(i);
    u.ExpectOnlyKeys({"id", "start_s", "end_s", "labels"});
    Utterance utt;
    utt.id = u.Member("id").Identifier();
    if (!ids.insert(utt.id).second) u.Member("id").Fail(StrCat("duplicate utterance id ", Quote(utt.id)));
    utt.start_s = u.Member("start_s").NumberInRange(0, 1e6);
    const JsonValue end = u.Member("end_s");
    utt.end_s = end.NumberInRange(0, 1e6);
    if (utt.end_s <= utt.start_s) {
      end.Fail(StrCat("expected end_s > start_s (", utt.start_s, "), ", end.Got()));
    }
    if (!session->utterances.empty() && utt.start_s < session->utterances.back().end_s) {
      u.Member("start_s").Fail(StrCat("utterance ", Quote(utt.id), " starts before utterance ",
                                      Quote(session->utterances.back().id), " ends (",
                                      session->utterances.back().end_s, " s)"));
    }
    const JsonValue labels = u.Member("labels");
    utt.labels = labels.String();
    ExpectFile(labels, dir, utt.labels, "label file");
    session->utterances.push_back(utt);
  }
}

void ParseBeads(const JsonValue& root, Session* session) {
  const JsonValue palette = root.Member("palette");
  std::set<std::string> colours;
  for (size_t i = 0; i < palette.ArraySize(); ++i) {
    const JsonValue p = palette.Element(i);
    p.ExpectOnlyKeys({"name", "rgb"});
    PaletteColour colour;
    colour.name = p.Member("name").Identifier();
    if (!colours.insert(colour.name).second) p.Member("name").Fail(StrCat("duplicate colour ", Quote(colour.name)));
    const JsonValue rgb = p.Member("rgb");
    if (rgb.ArraySize() != 3) rgb.Fail(StrCat("expected [r, g, b], ", rgb.Got()));
    for (size_t k = 0; k < 3; ++k) colour.rgb[k] = static_cast<int>(rgb.Element(k).IntegerInRange(0, 255));
    session->palette.push_back(colour);
  }
  const JsonValue beads = root.Member("beads");
  if (beads.ArraySize() == 0) beads.Fail("expected at least one bead");
  std::set<std::string> ids;
  const std::vector<std::string>& regions = BeadRegions();
  for (size_t i = 0; i < beads.ArraySize(); ++i) {
    const JsonValue b = beads.Element(i);
    b.ExpectOnlyKeys({"id", "name", "colour", "region", "rigid", "nominal_m"});
    BeadSpec bead;
    bead.id = b.Member("id").Identifier();
    if (!ids.insert(bead.id).second) b.Member("id").Fail(StrCat("duplicate bead id ", Quote(bead.id)));
    bead.name = b.FindMember("name") ? b.Member("name").String() : bead.id;
    const JsonValue colour = b.Member("colour");
    bead.colour = colour.String();
    if (!colours.count(bead.colour)) {
      colour.Fail(StrCat("expected a colour of /palette (", Join(colours, ", "), "), ",
                         colour.Got()));
    }
    const JsonValue region = b.Member("region");
    bead.region = region.String();
    if (std::find(regions.begin(), regions.end(), bead.region) == regions.end()) {
      region.Fail(StrCat("expected a face region (", Join(regions, ", "), "), ", region.Got()));
    }
    bead.rigid = b.FindMember("rigid") ? b.Member("rigid").Bool() : false;
    if (b.FindMember("nominal_m")) {
      const JsonValue nominal = b.Member("nominal_m");
      if (nominal.ArraySize() != 3) nominal.Fail(StrCat("expected [x, y, z] in metres, ", nominal.Got()));
      std::array<double, 3> xyz{};
      for (size_t k = 0; k < 3; ++k) xyz[k] = nominal.Element(k).Number();
      bead.nominal_m = xyz;
    }
    session->beads.push_back(bead);
  }
}

}  // namespace

std::string MediaSource::ImagePath(int64_t index) const {
  FACEWORK_CHECK(kind == Kind::kImageSequence);
  const int64_t n = first_index + index;
  // The pattern was validated to hold one integer conversion.
  std::vector<char> buffer(path.size() + 32);
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wformat-nonliteral"
  std::snprintf(buffer.data(), buffer.size(), path.c_str(), static_cast<int>(n));
#pragma GCC diagnostic pop
  return std::string(buffer.data());
}

const std::vector<std::string>& BeadRegions() {
  static const std::vector<std::string> regions = {
      "forehead", "nose",      "temple",    "cheek", "upper_lip", "lower_lip", "lip_corner",
      "inner_lip", "chin",     "jaw",       "throat", "other"};
  return regions;
}

fs::path Session::Resolve(const std::string& relative) const {
  const fs::path p(relative);
  return p.is_absolute() ? p : directory / p;
}

const SessionCamera* Session::FindCamera(const std::string& id) const {
  for (const SessionCamera& camera : cameras) {
    if (camera.id == id) return &camera;
  }
  return nullptr;
}

int Session::PaletteIndex(const std::string& name) const {
  for (size_t i = 0; i < palette.size(); ++i) {
    if (palette[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<std::string> Session::BeadIds() const {
  std::vector<std::string> ids;
  for (const BeadSpec& b : beads) ids.push_back(b.id);
  return ids;
}

int Session::BeadIndex(const std::string& id) const {
  for (size_t i = 0; i < beads.size(); ++i) {
    if (beads[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

Session LoadSession(const fs::path& dir_or_file) {
  std::error_code ec;
  const bool is_file = !fs::is_directory(dir_or_file, ec) && dir_or_file.extension() == ".json";
  const fs::path file = is_file ? dir_or_file : dir_or_file / "session.json";
  if (!fs::exists(file, ec)) {
    throw Error(StrCat(file.string(), ": no session here (expected a session folder with a "
                       "session.json)"));
  }
  const nlohmann::json json = JsonValue::ParseFile(file);
  const JsonValue root(json, file.string(), "");
  if (!json.is_object()) root.Fail(StrCat("expected a JSON object, ", root.Got()));
  root.ExpectOnlyKeys({"format", "format_version", "name", "cameras", "calibration", "audio",
                       "utterances", "palette", "beads", "derived"});
  const JsonValue format = root.Member("format");
  if (format.String() != kFormatTag) {
    format.Fail(StrCat("expected \"", kFormatTag, "\", ", format.Got()));
  }
  Session session;
  const JsonValue version = root.Member("format_version");
  session.format_version = static_cast<int>(version.IntegerInRange(1, 1000000));
  if (session.format_version > kSessionFormatVersion) {
    version.Fail(StrCat("this session was written by a newer facework (format version ",
                        session.format_version, "); this build reads up to version ",
                        kSessionFormatVersion));
  }
  session.directory = fs::absolute(file).parent_path();
  session.name = root.FindMember("name") ? root.Member("name").String() : session.directory.filename().string();
  ParseCameras(root, session.directory, &session);
  ParseCalibration(root, session.directory, &session);
  if (const auto audio = root.FindMember("audio")) {
    session.audio = audio->String();
    ExpectFile(*audio, session.directory, *session.audio, "audio file");
  }
  ParseUtterances(root, session.directory, &session);
  ParseBeads(root, &session);
  if (const auto derived = root.FindMember("derived")) {
    session.derived = derived->String();
    if (session.derived.empty()) derived->Fail("expected a folder name, got \"\"");
  }
  return session;
}

void WriteSession(const Session& session) {
  nlohmann::json j;
  j["format"] = kFormatTag;
  j["format_version"] = kSessionFormatVersion;
  j["name"] = session.name;
  j["cameras"] = nlohmann::json::array();
  for (const SessionCamera& camera : session.cameras) {
    nlohmann::json c = {{"id", camera.id}};
    c.update(MediaSourceToJson(camera.footage));
    c["fps"] = camera.fps;
    c["width"] = camera.width;
    c["height"] = camera.height;
    c["time_offset_s"] = camera.time_offset_s;
    j["cameras"].push_back(c);
  }
  const BoardSpec& board = session.calibration.board;
  nlohmann::json b = {{"type", board.type == BoardSpec::Type::kCharuco ? "charuco" : "chessboard"},
                      {"squares_x", board.squares_x},
                      {"squares_y", board.squares_y},
                      {"square_size_m", board.square_size_m}};
  if (board.type == BoardSpec::Type::kCharuco) {
    b["marker_size_m"] = board.marker_size_m;
    b["dictionary"] = board.dictionary;
  }
  j["calibration"]["board"] = b;
  j["calibration"]["footage"] = nlohmann::json::object();
  for (const auto& [id, source] : session.calibration.footage) {
    j["calibration"]["footage"][id] = MediaSourceToJson(source);
  }
  if (session.calibration.file) j["calibration"]["file"] = *session.calibration.file;
  if (session.audio) j["audio"] = *session.audio;
  j["utterances"] = nlohmann::json::array();
  for (const Utterance& u : session.utterances) {
    j["utterances"].push_back(
        {{"id", u.id}, {"start_s", u.start_s}, {"end_s", u.end_s}, {"labels", u.labels}});
  }
  j["palette"] = nlohmann::json::array();
  for (const PaletteColour& p : session.palette) {
    j["palette"].push_back({{"name", p.name}, {"rgb", p.rgb}});
  }
  j["beads"] = nlohmann::json::array();
  for (const BeadSpec& bead : session.beads) {
    nlohmann::json jb = {{"id", bead.id},
                         {"name", bead.name},
                         {"colour", bead.colour},
                         {"region", bead.region},
                         {"rigid", bead.rigid}};
    if (bead.nominal_m) jb["nominal_m"] = *bead.nominal_m;
    j["beads"].push_back(jb);
  }
  j["derived"] = session.derived;
  WriteFileAtomically(session.directory / "session.json", j.dump(2) + "\n");
}

}  // namespace facework
