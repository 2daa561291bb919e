#include "convert/json.h"

#include <algorithm>
#include <cctype>
#include <cstddef>
#include <optional>
#include <utility>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/util/json_util.h>

namespace hexmesh::convert {
namespace {

// A strict JSON (RFC 8259) syntax check, run before protobuf's parser, which accepts some
// non-JSON (trailing commas) and reports syntax errors without a position.
struct SyntaxError {
  std::size_t offset = 0;
  std::string what;
};

class SyntaxScanner {
 public:
  explicit SyntaxScanner(std::string_view s) : s_(s) {}

  std::optional<SyntaxError> FirstError() {
    Space();
    if (!Value()) {
      if (AtEnd()) return SyntaxError{pos_, "unexpected end of the document"};
      return SyntaxError{pos_, what_.empty() ? "expected a value" : what_};
    }
    Space();
    if (pos_ != s_.size()) return SyntaxError{pos_, "unexpected text after the end of the document"};
    return std::nullopt;
  }

 private:
  static constexpr int kMaxDepth = 1000;

  bool AtEnd() const { return pos_ >= s_.size(); }
  char Peek() const { return AtEnd() ? '\0' : s_[pos_]; }
  void Space() {
    while (!AtEnd() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r')) ++pos_;
  }
  bool Fail(const char* what) {
    if (what_.empty()) what_ = what;
    return false;
  }
  bool Literal(std::string_view word) {
    if (s_.substr(pos_, word.size()) != word) return Fail("expected a value");
    pos_ += word.size();
    return true;
  }
  bool String() {
    if (Peek() != '"') return Fail("expected a string");
    ++pos_;
    while (!AtEnd()) {
      const char c = s_[pos_];
      if (c == '"') {
        ++pos_;
        return true;
      }
      if (static_cast<unsigned char>(c) < 0x20) return Fail("control character in a string");
      if (c == '\\') {
        ++pos_;
        if (AtEnd()) return Fail("unterminated string");
        const char e = s_[pos_];
        if (e == 'u') {
          for (int i = 0; i < 4; ++i) {
            ++pos_;
            if (AtEnd() || !std::isxdigit(static_cast<unsigned char>(s_[pos_]))) return Fail("bad \\u escape");
          }
        } else if (std::string_view("\"\\/bfnrt").find(e) == std::string_view::npos) {
          return Fail("bad escape in a string");
        }
      }
      ++pos_;
    }
    return Fail("unterminated string");
  }
  bool Digits() {
    const std::size_t start = pos_;
    while (!AtEnd() && std::isdigit(static_cast<unsigned char>(s_[pos_]))) ++pos_;
    return pos_ > start;
  }
  bool Number() {
    if (Peek() == '-') ++pos_;
    if (Peek() == '0') {
      ++pos_;
    } else if (!Digits()) {
      return Fail(AtEnd() ? "unexpected end of the document" : "expected a value");
    }
    if (Peek() == '.') {
      ++pos_;
      if (!Digits()) return Fail("expected a digit");
    }
    if (Peek() == 'e' || Peek() == 'E') {
      ++pos_;
      if (Peek() == '+' || Peek() == '-') ++pos_;
      if (!Digits()) return Fail("expected a digit");
    }
    return true;
  }
  bool Value() {
    if (++depth_ > kMaxDepth) return Fail("nested too deeply");
    bool ok = false;
    switch (Peek()) {
      case '{': ok = Object(); break;
      case '[': ok = Array(); break;
      case '"': ok = String(); break;
      case 't': ok = Literal("true"); break;
      case 'f': ok = Literal("false"); break;
      case 'n': ok = Literal("null"); break;
      default: ok = Number(); break;
    }
    --depth_;
    return ok;
  }
  bool Object() {
    ++pos_;  // '{'
    Space();
    if (Peek() == '}') {
      ++pos_;
      return true;
    }
    for (;;) {
      Space();
      if (Peek() != '"') return Fail(Peek() == '}' ? "trailing comma before '}'" : "expected a quoted field name");
      if (!String()) return false;
      Space();
      if (Peek() != ':') return Fail("expected ':' after a field name");
      ++pos_;
      Space();
      if (!Value()) return false;
      Space();
      if (Peek() == ',') {
        ++pos_;
        continue;
      }
      if (Peek() == '}') {
        ++pos_;
        return true;
      }
      return Fail(AtEnd() ? "unexpected end of the document, expected ',' or '}'" : "expected ',' or '}'");
    }
  }
  bool Array() {
    ++pos_;  // '['
    Space();
    if (Peek() == ']') {
      ++pos_;
      return true;
    }
    for (;;) {
      Space();
      if (Peek() == ']') return Fail("trailing comma before ']'");
      if (!Value()) return false;
      Space();
      if (Peek() == ',') {
        ++pos_;
        continue;
      }
      if (Peek() == ']') {
        ++pos_;
        return true;
      }
      return Fail(AtEnd() ? "unexpected end of the document, expected ',' or ']'" : "expected ',' or ']'");
    }
  }

  std::string_view s_;
  std::size_t pos_ = 0;
  int depth_ = 0;
  std::string what_;
};

std::string LineColumn(std::string_view s, std::size_t offset) {
  std::size_t line = 1;
  std::size_t column = 1;
  for (std::size_t i = 0; i < offset && i < s.size(); ++i) {
    if (s[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return "line " + std::to_string(line) + ", column " + std::to_string(column);
}

std::string FirstLine(std::string_view s) {
  const std::size_t nl = s.find('\n');
  std::string_view line = nl == std::string_view::npos ? s : s.substr(0, nl);
  while (!line.empty() && (line.back() == ' ' || line.back() == '.')) line.remove_suffix(1);
  return std::string(line);
}

// "invalid value 3 for type TYPE_STRING" -> "invalid value 3, expected a string";
// "invalid value "W" for type type.googleapis.com/hexmesh.v1.Prism.Axis" ->
// "invalid value "W", expected one of "X", "Y", "Z"". Other text is returned unchanged.
std::string DescribeInvalidValue(const std::string& text) {
  constexpr std::string_view kFor = " for type ";
  const std::size_t at = text.rfind(kFor);
  if (text.rfind("invalid value ", 0) != 0 || at == std::string::npos) return text;
  const std::string value_part = text.substr(0, at);
  const std::string type = text.substr(at + kFor.size());
  std::string expected;
  if (type == "TYPE_DOUBLE" || type == "TYPE_FLOAT") {
    expected = "a number";
  } else if (type == "TYPE_INT32" || type == "TYPE_INT64" || type == "TYPE_SINT32" || type == "TYPE_SINT64") {
    expected = "an integer";
  } else if (type == "TYPE_UINT32" || type == "TYPE_UINT64" || type == "TYPE_FIXED32" || type == "TYPE_FIXED64") {
    expected = "a non-negative integer";
  } else if (type == "TYPE_STRING") {
    expected = "a string";
  } else if (type == "TYPE_BOOL") {
    expected = "true or false";
  } else {
    const std::size_t slash = type.rfind('/');
    const std::string full_name = slash == std::string::npos ? type : type.substr(slash + 1);
    const auto* enum_type = google::protobuf::DescriptorPool::generated_pool()->FindEnumTypeByName(full_name);
    if (enum_type == nullptr) return text;
    expected = "one of";
    for (int i = 0; i < enum_type->value_count(); ++i) {
      if (enum_type->value(i)->number() == 0) continue;  // *_UNSPECIFIED
      expected += std::string(i > 1 ? ", " : " ") + "\"" + enum_type->value(i)->name() + "\"";
    }
  }
  return value_part + ", expected " + expected;
}

// Rewrites protobuf's "(a.b[1].c) name: Cannot find field." / "(a.b): invalid value ..." into
// "a.b[1].c.name: unknown field" / "a.b: invalid value ...".
std::string Rewrite(std::string_view raw) {
  std::string path;
  std::string_view rest = raw;
  if (!rest.empty() && rest.front() == '(') {
    const std::size_t close = rest.find(')');
    if (close != std::string_view::npos) {
      path = std::string(rest.substr(1, close - 1));
      rest.remove_prefix(close + 1);
      while (!rest.empty() && rest.front() == ' ') rest.remove_prefix(1);
    }
  }
  constexpr std::string_view kUnknown = ": Cannot find field.";
  if (rest.size() > kUnknown.size() && rest.substr(rest.size() - kUnknown.size()) == kUnknown) {
    const std::string name(rest.substr(0, rest.size() - kUnknown.size()));
    return (path.empty() ? name : path + "." + name) + ": unknown field \"" + name + "\"";
  }
  if (rest.find("Root element must be a message") != std::string_view::npos) {
    return "the document must be a JSON object";
  }
  if (!rest.empty() && rest.front() == ':') rest.remove_prefix(1);
  while (!rest.empty() && rest.front() == ' ') rest.remove_prefix(1);
  return (path.empty() ? std::string() : path + ": ") + DescribeInvalidValue(FirstLine(rest));
}

// Re-indents protobuf's compact JSON with 2 spaces per level, like a pretty printer,
// but arrays of scalars stay on one line (wrapped at ~100 columns), so DRM
// files ("planes": [0, 2, 6, 10]) are easy to read and edit.
class PrettyPrinter {
 public:
  explicit PrettyPrinter(std::string_view compact) : s_(compact) {}

  std::string Run() {
    Value(0);
    out_.push_back('\n');
    return std::move(out_);
  }

 private:
  static constexpr std::size_t kWidth = 100;

  char Peek() const { return pos_ < s_.size() ? s_[pos_] : '\0'; }

  // Length of the scalar token at pos_ (a string with escapes, a number or a literal).
  std::size_t ScalarLength() const {
    std::size_t i = pos_;
    if (i < s_.size() && s_[i] == '"') {
      ++i;
      while (i < s_.size() && s_[i] != '"') i += s_[i] == '\\' ? 2 : 1;
      return std::min(i + 1, s_.size()) - pos_;
    }
    while (i < s_.size() && std::string_view(",:]}").find(s_[i]) == std::string_view::npos) ++i;
    return i - pos_;
  }

  // True when the array starting at pos_ ('[') holds only scalars.
  bool FlatArray() const {
    for (std::size_t i = pos_ + 1; i < s_.size(); ++i) {
      const char c = s_[i];
      if (c == '"') {
        ++i;
        while (i < s_.size() && s_[i] != '"') i += s_[i] == '\\' ? 2 : 1;
        continue;
      }
      if (c == '{' || c == '[') return false;
      if (c == ']') return true;
    }
    return true;
  }

  void Emit(std::string_view text) {
    out_.append(text);
    const std::size_t nl = text.rfind('\n');
    column_ = nl == std::string_view::npos ? column_ + text.size() : text.size() - nl - 1;
  }
  void Newline(int indent) { Emit("\n" + std::string(static_cast<std::size_t>(indent), ' ')); }

  void Scalar() {
    const std::size_t n = ScalarLength();
    Emit(s_.substr(pos_, n));
    pos_ += n;
  }

  void Value(int indent) {
    const char c = Peek();
    if (c == '{') {
      Object(indent);
    } else if (c == '[') {
      Array(indent);
    } else {
      Scalar();
    }
  }

  void Object(int indent) {
    ++pos_;  // '{'
    if (Peek() == '}') {
      ++pos_;
      Emit("{}");
      return;
    }
    Emit("{");
    for (;;) {
      Newline(indent + 2);
      Scalar();  // the key
      ++pos_;    // ':'
      Emit(": ");
      Value(indent + 2);
      if (Peek() == ',') {
        ++pos_;
        Emit(",");
        continue;
      }
      ++pos_;  // '}'
      Newline(indent);
      Emit("}");
      return;
    }
  }

  void Array(int indent) {
    const bool flat = FlatArray();
    ++pos_;  // '['
    if (Peek() == ']') {
      ++pos_;
      Emit("[]");
      return;
    }
    Emit("[");
    const std::size_t wrap_column = column_;
    bool first = true;
    for (;;) {
      if (flat) {
        if (!first) {
          if (column_ + ScalarLength() + 2 > kWidth) {
            Newline(static_cast<int>(wrap_column));
          } else {
            Emit(" ");
          }
        }
        Scalar();
      } else {
        Newline(indent + 2);
        Value(indent + 2);
      }
      first = false;
      if (Peek() == ',') {
        ++pos_;
        Emit(",");
        continue;
      }
      ++pos_;  // ']'
      if (!flat) Newline(indent);
      Emit("]");
      return;
    }
  }

  std::string_view s_;
  std::size_t pos_ = 0;
  std::string out_;
  std::size_t column_ = 0;
};

}  // namespace

Status ParseJson(std::string_view json, google::protobuf::Message* message) {
  message->Clear();
  if (auto syntax = SyntaxScanner(json).FirstError()) {
    return InvalidArgument("invalid JSON at " + LineColumn(json, syntax->offset) + ": " + syntax->what);
  }
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const std::string text(json);
  const auto status = google::protobuf::util::JsonStringToMessage(text, message, options);
  if (status.ok()) return {};
  return InvalidArgument(Rewrite(std::string(status.message())));
}

Result<v1::MeshRequest> ParseMeshRequestJson(std::string_view json) {
  v1::MeshRequest request;
  if (Status s = ParseJson(json, &request); !s) return s.error();
  return request;
}

Result<v1::DividedModel> ParseDividedModelJson(std::string_view json) {
  v1::DividedModel drm;
  if (Status s = ParseJson(json, &drm); !s) return s.error();
  return drm;
}

std::string ToJson(const google::protobuf::Message& message, JsonNames names) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = false;
  options.always_print_primitive_fields = true;
  options.preserve_proto_field_names = names == JsonNames::kProtoNames;
  std::string compact;
  // Printing a well-formed message cannot fail (no Any fields in this schema).
  (void)google::protobuf::util::MessageToJsonString(message, &compact, options);
  return PrettyPrinter(compact).Run();
}

}  // namespace hexmesh::convert
