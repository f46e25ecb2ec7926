#include "robdvt/path/path_model_json.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "robdvt/path/path_model_validation.h"

namespace robdvt {
namespace {

[[noreturn]] void fail(const std::string& field, const std::string& problem) {
  throw std::runtime_error("field '" + field + "': " + problem);
}

// ----------------------------------------------------------------------------- strict JSON
// RFC 8259 and nothing more: no comments, no single quotes, no NaN/Infinity/hex, nothing after the
// top-level value; a number must be finite as a double. Numbers keep their text, so that integer
// fields can refuse "3.0" and reals are converted exactly (from_chars, shortest round trip).
struct JsonValue {
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject };
  Type type = Type::kNull;
  std::string text;  // number literal or string contents
  std::vector<JsonValue> items;                              // array elements
  std::vector<std::pair<std::string, JsonValue>> members;    // object members, in order

  const char* typeName() const {
    switch (type) {
      case Type::kNull: return "null";
      case Type::kBool: return "a boolean";
      case Type::kNumber: return "a number";
      case Type::kString: return "a string";
      case Type::kArray: return "a list";
      case Type::kObject: return "an object";
    }
    return "a value";
  }
};

class JsonParser {
 public:
  static constexpr int kMaxDepth = 8;  // the schema nests 3 deep

  explicit JsonParser(const std::string& text) : text_(text) {}

  JsonValue document() {
    JsonValue value = parseValue(0);
    skipSpace();
    if (at_ != text_.size()) error("unexpected text after the JSON object");
    return value;
  }

 private:
  [[noreturn]] void error(const std::string& what) const {
    std::size_t line = 1, column = 1;
    for (std::size_t i = 0; i < at_ && i < text_.size(); ++i) {
      if (text_[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    throw std::runtime_error("not valid JSON: line " + std::to_string(line) + ", column " +
                             std::to_string(column) + ": " + what);
  }

  void skipSpace() {
    while (at_ < text_.size() &&
           (text_[at_] == ' ' || text_[at_] == '\t' || text_[at_] == '\n' || text_[at_] == '\r')) {
      ++at_;
    }
  }

  bool consume(char c) {
    skipSpace();
    if (at_ < text_.size() && text_[at_] == c) {
      ++at_;
      return true;
    }
    return false;
  }

  void expect(char c, const char* what) {
    if (!consume(c)) error(std::string("expected ") + what);
  }

  JsonValue parseValue(int depth) {
    if (depth > kMaxDepth) error("nested deeper than " + std::to_string(kMaxDepth));
    skipSpace();
    if (at_ >= text_.size()) error("unexpected end of text, expected a value");
    const char c = text_[at_];
    JsonValue value;
    if (c == '{') {
      ++at_;
      value.type = JsonValue::Type::kObject;
      if (consume('}')) return value;
      do {
        skipSpace();
        if (at_ >= text_.size() || text_[at_] != '"') error("expected a \"key\"");
        std::string key = parseString();
        expect(':', "':' after a key");
        value.members.emplace_back(std::move(key), parseValue(depth + 1));
      } while (consume(','));
      expect('}', "',' or '}'");
    } else if (c == '[') {
      ++at_;
      value.type = JsonValue::Type::kArray;
      if (consume(']')) return value;
      do {
        value.items.push_back(parseValue(depth + 1));
      } while (consume(','));
      expect(']', "',' or ']'");
    } else if (c == '"') {
      value.type = JsonValue::Type::kString;
      value.text = parseString();
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      value.type = JsonValue::Type::kNumber;
      value.text = parseNumber();
    } else if (literal("true") || literal("false")) {
      value.type = JsonValue::Type::kBool;
    } else if (literal("null")) {
      value.type = JsonValue::Type::kNull;
    } else {
      error("expected a value (object, list, string, number, true, false or null)");
    }
    return value;
  }

  bool literal(const char* word) {
    const std::size_t length = std::strlen(word);
    if (text_.compare(at_, length, word) != 0) return false;
    at_ += length;
    return true;
  }

  std::string parseNumber() {
    const std::size_t start = at_;
    const auto digits = [&] {
      const std::size_t first = at_;
      while (at_ < text_.size() && text_[at_] >= '0' && text_[at_] <= '9') ++at_;
      return at_ > first;
    };
    if (text_[at_] == '-') ++at_;
    if (at_ < text_.size() && text_[at_] == '0') {
      ++at_;
    } else if (!digits()) {
      error("a number needs digits");
    }
    if (at_ < text_.size() && text_[at_] == '.') {
      ++at_;
      if (!digits()) error("a number needs digits after '.'");
    }
    if (at_ < text_.size() && (text_[at_] == 'e' || text_[at_] == 'E')) {
      ++at_;
      if (at_ < text_.size() && (text_[at_] == '+' || text_[at_] == '-')) ++at_;
      if (!digits()) error("a number needs digits in its exponent");
    }
    if (at_ < text_.size() && (std::isalnum(static_cast<unsigned char>(text_[at_])) || text_[at_] == '.')) {
      error("not a JSON number");
    }
    return text_.substr(start, at_ - start);
  }

  std::string parseString() {
    ++at_;  // the opening quote
    std::string out;
    while (true) {
      if (at_ >= text_.size()) error("unterminated string");
      const unsigned char c = static_cast<unsigned char>(text_[at_++]);
      if (c == '"') return out;
      if (c < 0x20) error("a control character inside a string");
      if (c != '\\') {
        out += static_cast<char>(c);
        continue;
      }
      if (at_ >= text_.size()) error("unterminated string");
      const char escape = text_[at_++];
      switch (escape) {
        case '"': out += '"'; break;
        case '\\': out += '\\'; break;
        case '/': out += '/'; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': appendUtf8(out, codePoint()); break;
        default: error(std::string("unknown escape '\\") + escape + "'");
      }
    }
  }

  unsigned hex4() {
    if (at_ + 4 > text_.size()) error("\\u needs 4 hex digits");
    unsigned value = 0;
    for (int i = 0; i < 4; ++i) {
      const char c = text_[at_++];
      value <<= 4;
      if (c >= '0' && c <= '9') value |= static_cast<unsigned>(c - '0');
      else if (c >= 'a' && c <= 'f') value |= static_cast<unsigned>(c - 'a' + 10);
      else if (c >= 'A' && c <= 'F') value |= static_cast<unsigned>(c - 'A' + 10);
      else error("\\u needs 4 hex digits");
    }
    return value;
  }

  unsigned codePoint() {
    const unsigned high = hex4();
    if (high < 0xD800 || high > 0xDFFF) return high;
    if (high > 0xDBFF || text_.compare(at_, 2, "\\u") != 0) error("a lone UTF-16 surrogate");
    at_ += 2;
    const unsigned low = hex4();
    if (low < 0xDC00 || low > 0xDFFF) error("a lone UTF-16 surrogate");
    return 0x10000 + ((high - 0xD800) << 10) + (low - 0xDC00);
  }

  static void appendUtf8(std::string& out, unsigned code) {
    if (code < 0x80) {
      out += static_cast<char>(code);
    } else if (code < 0x800) {
      out += static_cast<char>(0xC0 | (code >> 6));
      out += static_cast<char>(0x80 | (code & 0x3F));
    } else if (code < 0x10000) {
      out += static_cast<char>(0xE0 | (code >> 12));
      out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (code & 0x3F));
    } else {
      out += static_cast<char>(0xF0 | (code >> 18));
      out += static_cast<char>(0x80 | ((code >> 12) & 0x3F));
      out += static_cast<char>(0x80 | ((code >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (code & 0x3F));
    }
  }

  const std::string& text_;
  std::size_t at_ = 0;
};

// ------------------------------------------------------------------------------- the schema
// An object's members by key; every key must be one of `known`, given once, and each one read.
class Fields {
 public:
  Fields(const JsonValue& object, std::string path, std::initializer_list<const char*> known)
      : path_(std::move(path)) {
    if (object.type != JsonValue::Type::kObject) {
      fail(path_.empty() ? std::string("(document)") : path_, std::string("expected an object, got ") + object.typeName());
    }
    for (const auto& [key, value] : object.members) {
      const bool listed = std::find_if(known.begin(), known.end(), [&](const char* k) { return key == k; }) != known.end();
      if (!listed) {
        std::string names;
        for (const char* k : known) names += std::string(names.empty() ? "" : ", ") + k;
        fail(name(key), "unknown field (known: " + names + ")");
      }
      if (!members_.emplace(key, &value).second) fail(name(key), "given twice (a JSON object takes each key once)");
    }
  }

  std::string name(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  const JsonValue& at(const std::string& key) const {
    const auto found = members_.find(key);
    if (found == members_.end()) fail(name(key), "missing");
    return *found->second;
  }

 private:
  std::string path_;
  std::map<std::string, const JsonValue*> members_;
};

std::string describe(const JsonValue& value) {
  if (value.type == JsonValue::Type::kNumber) return value.text;
  if (value.type == JsonValue::Type::kString) return "the string \"" + value.text + "\"";
  return value.typeName();
}

double toNumber(const JsonValue& value, const std::string& field) {
  if (value.type != JsonValue::Type::kNumber) fail(field, "expected a number, got " + describe(value));
  double number = 0.0;
  const char* end = value.text.data() + value.text.size();
  const auto result = std::from_chars(value.text.data(), end, number);
  if (result.ec != std::errc() || result.ptr != end || !std::isfinite(number)) {
    fail(field, "expected a finite number, got " + value.text);
  }
  return number;
}

std::int64_t toInteger(const JsonValue& value, const std::string& field) {
  if (value.type != JsonValue::Type::kNumber || value.text.find_first_of(".eE") != std::string::npos) {
    fail(field, "expected an integer, got " + describe(value));
  }
  std::int64_t number = 0;
  const char* end = value.text.data() + value.text.size();
  const auto result = std::from_chars(value.text.data(), end, number);
  if (result.ec != std::errc() || result.ptr != end) fail(field, "expected a 64-bit integer, got " + value.text);
  return number;
}

template <int N>
Eigen::Matrix<double, N, 1> toVector(const Fields& fields, const std::string& key) {
  const JsonValue& node = fields.at(key);
  if (node.type != JsonValue::Type::kArray || node.items.size() != N) {
    fail(key, "expected " + std::to_string(N) + " numbers, got " +
                  (node.type == JsonValue::Type::kArray ? std::to_string(node.items.size()) : describe(node)));
  }
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v[i] = toNumber(node.items[i], key + "[" + std::to_string(i) + "]");
  return v;
}

PathKernelLayout toLayout(const Fields& parent, const std::string& key) {
  const Fields fields(parent.at(key), key, {"count", "h", "theta"});
  PathKernelLayout layout;
  const std::int64_t count = toInteger(fields.at("count"), key + ".count");
  if (count < 2 || count > kPathMaxKernels) {
    fail(key + ".count", std::to_string(count) + " is outside [2, " + std::to_string(kPathMaxKernels) + "]");
  }
  layout.count = static_cast<int>(count);
  layout.h = toNumber(fields.at("h"), key + ".h");
  layout.theta = toNumber(fields.at("theta"), key + ".theta");
  return layout;
}

std::vector<double> toWeights(const Fields& fields, const std::string& key, int count) {
  const JsonValue& node = fields.at(key);
  const std::string expected = "expected 3×" + std::to_string(count) + " numbers";
  if (node.type != JsonValue::Type::kArray || node.items.size() != 3) fail(key, expected + " (3 rows)");
  std::vector<double> weights;
  for (std::size_t axis = 0; axis < 3; ++axis) {
    const JsonValue& row = node.items[axis];
    if (row.type != JsonValue::Type::kArray || row.items.size() != static_cast<std::size_t>(count)) {
      fail(key, expected + ", got " +
                    (row.type == JsonValue::Type::kArray ? std::to_string(row.items.size()) : describe(row)) +
                    " in row " + std::to_string(axis));
    }
    for (std::size_t i = 0; i < row.items.size(); ++i) {
      weights.push_back(toNumber(row.items[i], key + "[" + std::to_string(axis) + "][" + std::to_string(i) + "]"));
    }
  }
  return weights;
}

void appendNumber(std::string& out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out.append(buffer, result.ptr);
}

void appendList(std::string& out, const double* values, int count) {
  out += '[';
  for (int i = 0; i < count; ++i) {
    if (i > 0) out += ", ";
    appendNumber(out, values[i]);
  }
  out += ']';
}

void appendString(std::string& out, const std::string& text) {
  out += '"';
  for (const char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof(buffer), "\\u%04x", c);
      out += buffer;
    } else {
      out += c;
    }
  }
  out += '"';
}

void appendLayout(std::string& out, const char* key, const PathKernelLayout& layout) {
  out += std::string("  \"") + key + "\": {\"count\": " + std::to_string(layout.count) + ", \"h\": ";
  appendNumber(out, layout.h);
  out += ", \"theta\": ";
  appendNumber(out, layout.theta);
  out += "},\n";
}

void appendWeights(std::string& out, const char* key, const std::vector<double>& weights, int count) {
  out += std::string("  \"") + key + "\": [\n";
  for (int axis = 0; axis < 3; ++axis) {
    out += "    ";
    appendList(out, weights.data() + axis * count, count);
    out += axis < 2 ? ",\n" : "\n";
  }
  out += "  ],\n";
}

}  // namespace

PathModelData pathModelDataFromJson(const std::string& text) {
  const JsonValue root = JsonParser(text).document();
  if (root.type != JsonValue::Type::kObject) throw std::runtime_error("not a JSON object");
  const Fields fields(root, "",
                      {"format", "version", "id", "source", "path_length", "modulation_a", "position_kernels",
                       "orientation_kernels", "weights_position", "weights_orientation", "x0", "xg", "eq0", "eqg",
                       "qg"});
  const JsonValue& format = fields.at("format");
  if (format.type != JsonValue::Type::kString || format.text != kPathModelFormat) {
    fail("format", std::string("expected \"") + kPathModelFormat + "\"");
  }
  const std::int64_t version = toInteger(fields.at("version"), "version");
  if (version != kPathModelFormatVersion) {
    fail("version", "unsupported version " + std::to_string(version) + " (this build reads " +
                        std::to_string(kPathModelFormatVersion) + ")");
  }
  PathModelData data;
  data.id = toInteger(fields.at("id"), "id");
  const JsonValue& source = fields.at("source");
  if (source.type != JsonValue::Type::kString) fail("source", "expected a string, got " + describe(source));
  data.source = source.text;
  data.path_length = toNumber(fields.at("path_length"), "path_length");
  data.modulation_a = toNumber(fields.at("modulation_a"), "modulation_a");
  data.position_kernels = toLayout(fields, "position_kernels");
  data.orientation_kernels = toLayout(fields, "orientation_kernels");
  data.weights_position = toWeights(fields, "weights_position", data.position_kernels.count);
  data.weights_orientation = toWeights(fields, "weights_orientation", data.orientation_kernels.count);
  data.x0 = toVector<3>(fields, "x0");
  data.xg = toVector<3>(fields, "xg");
  data.eq0 = toVector<3>(fields, "eq0");
  data.eqg = toVector<3>(fields, "eqg");
  data.qg = toVector<4>(fields, "qg");
  return data;
}

PathModelData loadPathModelJson(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw std::runtime_error(path + ": cannot open");
  std::stringstream text;
  text << file.rdbuf();
  try {
    return pathModelDataFromJson(text.str());
  } catch (const std::runtime_error& error) {
    throw std::runtime_error(path + ": " + error.what());
  }
}

std::string pathModelDataToJson(const PathModelData& data) {
  if (const auto problem = checkPathModelStructure(data)) throw std::invalid_argument(*problem);
  std::string out = "{\n";
  out += std::string("  \"format\": \"") + kPathModelFormat + "\",\n";
  out += "  \"version\": " + std::to_string(kPathModelFormatVersion) + ",\n";
  out += "  \"id\": " + std::to_string(data.id) + ",\n";
  out += "  \"source\": ";
  appendString(out, data.source);
  out += ",\n  \"path_length\": ";
  appendNumber(out, data.path_length);
  out += ",\n  \"modulation_a\": ";
  appendNumber(out, data.modulation_a);
  out += ",\n";
  appendLayout(out, "position_kernels", data.position_kernels);
  appendLayout(out, "orientation_kernels", data.orientation_kernels);
  appendWeights(out, "weights_position", data.weights_position, data.position_kernels.count);
  appendWeights(out, "weights_orientation", data.weights_orientation, data.orientation_kernels.count);
  const auto vector_field = [&out](const char* key, const double* values, int count, bool last) {
    out += std::string("  \"") + key + "\": ";
    appendList(out, values, count);
    out += last ? "\n" : ",\n";
  };
  vector_field("x0", data.x0.data(), 3, false);
  vector_field("xg", data.xg.data(), 3, false);
  vector_field("eq0", data.eq0.data(), 3, false);
  vector_field("eqg", data.eqg.data(), 3, false);
  vector_field("qg", data.qg.data(), 4, true);
  out += "}\n";
  return out;
}

}  // namespace robdvt
