#include "common/config/config.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/io/tokenizer.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>
#include <string_view>

namespace rfdi {
namespace pb = google::protobuf;
using config::Config;

namespace {

class Collector : public pb::io::ErrorCollector {
 public:
  explicit Collector(std::string origin) : origin_(std::move(origin)) {}
  void AddError(int line, pb::io::ColumnNumber col, const std::string& msg) override {
    if (!first_.empty()) return;
    first_ = printable(origin_ + ":" + std::to_string(line + 1) + ":" + std::to_string(col + 1) +
                       ": " + msg);
  }
  void AddWarning(int, pb::io::ColumnNumber, const std::string&) override {}
  [[nodiscard]] const std::string& first() const { return first_; }

 private:
  std::string origin_, first_;
};

// A copy of `m` holding field `f` only.
std::unique_ptr<pb::Message> only_field(const pb::Message& m, const pb::FieldDescriptor* f) {
  std::unique_ptr<pb::Message> out(m.New());
  out->CopyFrom(m);
  std::vector<const pb::FieldDescriptor*> fields;
  out->GetReflection()->ListFields(*out, &fields);
  for (const auto* g : fields) {
    if (g != f) out->GetReflection()->ClearField(out.get(), g);
  }
  return out;
}

// base <- overlay, field by field: nested messages merge, repeated fields are replaced.
void merge_replace(pb::Message* base, const pb::Message& overlay) {
  const pb::Reflection* rb = base->GetReflection();
  const pb::Reflection* ro = overlay.GetReflection();
  std::vector<const pb::FieldDescriptor*> fields;
  ro->ListFields(overlay, &fields);
  for (const auto* f : fields) {
    if (!f->is_repeated() && f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      merge_replace(rb->MutableMessage(base, f), ro->GetMessage(overlay, f));
      continue;
    }
    if (f->is_repeated()) rb->ClearField(base, f);
    base->MergeFrom(*only_field(overlay, f));
  }
}

// Records "path -> origin:line" for every field set in `m`.
void record_origins(const pb::Message& m, const std::string& prefix, const std::string& origin,
                    const pb::TextFormat::ParseInfoTree* tree,
                    std::map<std::string, std::string>& out) {
  std::vector<const pb::FieldDescriptor*> fields;
  m.GetReflection()->ListFields(m, &fields);
  for (const auto* f : fields) {
    const std::string path = prefix.empty() ? f->name() : prefix + "." + f->name();
    if (f->is_repeated()) {
      for (auto it = out.lower_bound(path); it != out.end() && it->first.rfind(path, 0) == 0;) {
        it = out.erase(it);
      }
    }
    auto where = [&](int index) {
      if (tree == nullptr) return origin;
      const auto loc = tree->GetLocation(f, index);
      return loc.line >= 0 ? origin + ":" + std::to_string(loc.line + 1) : origin;
    };
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      const pb::Reflection* r = m.GetReflection();
      if (f->is_repeated()) {
        for (int i = 0; i < r->FieldSize(m, f); ++i) {
          const std::string p = path + "[" + std::to_string(i) + "]";
          out[p] = where(i);
          record_origins(r->GetRepeatedMessage(m, f, i), p, origin,
                         tree ? tree->GetTreeForNested(f, i) : nullptr, out);
        }
      } else {
        record_origins(r->GetMessage(m, f), path, origin,
                       tree ? tree->GetTreeForNested(f, -1) : nullptr, out);
      }
    } else {
      out[path] = where(f->is_repeated() ? 0 : -1);
    }
  }
}

std::string field_list(const pb::Descriptor* d) {
  std::string s;
  for (int i = 0; i < d->field_count(); ++i) s += (i ? ", " : "") + d->field(i)->name();
  return s;
}

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t");
  const auto e = s.find_last_not_of(" \t");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

}  // namespace

ConfigBuilder::ConfigBuilder() { add_text(kDefaultsText, "defaults.pbtxt"); }

void ConfigBuilder::add_text(const std::string& text, const std::string& origin) {
  if (text.size() > kMaxConfigBytes) {
    throw ConfigError(origin + ": " + std::to_string(text.size()) +
                      " bytes; a configuration is at most " + std::to_string(kMaxConfigBytes));
  }
  Config overlay;
  pb::TextFormat::Parser parser;
  Collector errors(origin);
  pb::TextFormat::ParseInfoTree tree;
  parser.RecordErrorsTo(&errors);
  parser.WriteLocationsTo(&tree);
  if (!parser.ParseFromString(text, &overlay)) {
    throw ConfigError(errors.first().empty() ? origin + ": malformed configuration"
                                             : errors.first());
  }
  layer(overlay, origin, &tree);
}

void ConfigBuilder::add_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(printable(path) + ": cannot read configuration file");
  // Read at most one byte more than a configuration may hold (a device or a fifo may not end).
  std::string text(kMaxConfigBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) throw ConfigError(printable(path) + ": cannot read configuration file");
  text.resize(static_cast<size_t>(in.gcount()));
  add_text(text, path);
}

void ConfigBuilder::layer(const Config& overlay, const std::string& origin,
                          const pb::TextFormat::ParseInfoTree* tree) {
  merge_replace(&cfg_, overlay);
  record_origins(overlay, "", origin, tree, origin_);
}

void ConfigBuilder::set(const std::string& assignment, const std::string& flag) {
  const std::string who = flag + " '" + printable(assignment) + "'";
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError(who + ": expected PATH=VALUE, e.g. detector.beta=150");
  }
  const std::string path = trim(assignment.substr(0, eq));
  const std::string value = trim(assignment.substr(eq + 1));
  const pb::Descriptor* d = Config::descriptor();
  std::vector<std::string> parts;
  std::stringstream ps(path);
  for (std::string part; std::getline(ps, part, '.');) parts.push_back(part);
  std::string open, close;
  for (size_t i = 0; i < parts.size(); ++i) {
    const pb::FieldDescriptor* f = d->FindFieldByName(parts[i]);
    if (f == nullptr) {
      throw ConfigError(who + ": " + d->full_name() + " has no field '" + printable(parts[i]) +
                        "' (fields: " + field_list(d) + ")");
    }
    const bool last = i + 1 == parts.size();
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      if (last || f->is_repeated()) {
        throw ConfigError(who + ": '" + printable(parts[i]) + "' is " +
                          (f->is_repeated() ? "a list of messages; set it in a config file"
                                            : "a message; name one of its fields (" +
                                                  field_list(f->message_type()) + ")"));
      }
      open += f->name() + " { ";
      close = " }" + close;
      d = f->message_type();
      continue;
    }
    if (!last) throw ConfigError(who + ": '" + printable(parts[i]) + "' is not a message");
    std::string v = value;
    if (f->cpp_type() != pb::FieldDescriptor::CPPTYPE_STRING) {
      // A number, an enum name or true/false (a list: separated by commas), nothing the text
      // format would read as more fields.
      for (const char c : value) {
        if (!std::isalnum(static_cast<unsigned char>(c)) &&
            std::string_view("+-._, ").find(c) == std::string_view::npos) {
          throw ConfigError(who + ": '" + printable(parts[i]) + "' expects " +
                            (f->is_repeated() ? "values separated by commas" : "one value") +
                            ", got '" + printable(value) + "'");
        }
      }
    }
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_STRING) {
      std::string q = "\"";
      for (char c : value) {
        if (c == '"' || c == '\\') q += '\\';
        q += c;
      }
      v = q + "\"";
    }
    if (value.empty()) throw ConfigError(who + ": no value given");
    open += f->name() + (f->is_repeated() ? ": [" + v + "]" : ": " + v);
  }
  Config overlay;
  pb::TextFormat::Parser parser;
  Collector errors(who);
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(open + close, &overlay)) {
    std::string msg = errors.first();
    // Drop the snippet's line:column; the flag is the location.
    const auto p = msg.find(": ", who.size());
    throw ConfigError(who + ": " + (p == std::string::npos ? msg : msg.substr(p + 2)));
  }
  layer(overlay, who, nullptr);
}

void ConfigBuilder::add_mismatch(const std::string& assignment) {
  const auto eq = assignment.find('=');
  const std::string name = assignment.substr(0, eq);
  static const char* kNames[] = {"p1", "p2", "p3", "fd1", "fd2", "fs1", "fs2"};
  bool known = false;
  for (const char* n : kNames) known |= name == n;
  if (eq == std::string::npos || !known) {
    throw ConfigError("--model-mismatch '" + printable(assignment) +
                      "': expected NAME=FACTOR with NAME one of p1 p2 p3 fd1 fd2 fs1 fs2");
  }
  set("plant.mismatch." + assignment, "--model-mismatch");
}

void ConfigBuilder::add_fault(const std::string& spec) {
  const std::string who = "--fault '" + printable(spec) + "'";
  config::FaultConfig f;
  std::stringstream ss(spec);
  std::vector<std::string> seen;
  for (std::string item; std::getline(ss, item, ',');) {
    const auto eq = item.find('=');
    if (eq == std::string::npos) {
      throw ConfigError(who + ": expected KEY=VALUE, got '" + printable(item) + "'");
    }
    std::string key = trim(item.substr(0, eq));
    const std::string val = trim(item.substr(eq + 1));
    if (key == "onset_s") key = "onset";
    if (std::find(seen.begin(), seen.end(), key) != seen.end()) {
      throw ConfigError(who + ": " + key + " given twice");
    }
    seen.push_back(key);
    auto number = [&]() {
      size_t used = 0;
      double x = 0;
      try {
        x = std::stod(val, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != val.size() || val.empty() || !std::isfinite(x)) {
        throw ConfigError(who + ": " + key + " expects a finite number, got '" + printable(val) + "'");
      }
      return x;
    };
    if (key == "joint") {
      const double j = number();
      if (j != std::floor(j) || std::abs(j) > 1e6) {
        throw ConfigError(who + ": joint expects a joint number, got '" + printable(val) + "'");
      }
      f.set_joint(static_cast<int>(j));
    } else if (key == "type") {
      const auto* e = config::FaultType_descriptor()->FindValueByName(
          [&] {
            std::string u;
            for (char c : val) u += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
            return u;
          }());
      if (e == nullptr || e->number() == 0) {
        throw ConfigError(who + ": unknown fault type '" + printable(val) +
                          "' (expected free_swinging, locked, ramp or saturated)");
      }
      f.set_type(static_cast<config::FaultType>(e->number()));
    } else if (key == "onset") {
      f.set_onset_s(number());
    } else if (key == "slope") {
      f.set_slope(number());
    } else if (key == "tau_max") {
      f.set_tau_max(number());
    } else {
      throw ConfigError(who + ": unknown key '" + printable(key) +
                        "' (expected joint, type, onset, slope, tau_max)");
    }
  }
  if (!f.has_joint()) throw ConfigError(who + ": missing joint=N");
  if (!f.has_type()) throw ConfigError(who + ": missing type=free_swinging|locked|ramp|saturated");
  if (f.has_slope() && f.type() != config::RAMP) throw ConfigError(who + ": slope is for type=ramp only");
  if (f.has_tau_max() && f.type() != config::SATURATED) {
    throw ConfigError(who + ": tau_max is for type=saturated only");
  }
  cli_faults_.push_back(f);
  cli_fault_specs_.push_back(who);
}

config::Config ConfigBuilder::config() const {
  Config c = cfg_;
  if (!cli_faults_.empty()) {
    c.clear_faults();
    for (const auto& f : cli_faults_) *c.add_faults() = f;
  }
  return c;
}

std::string ConfigBuilder::origin(const std::string& path) const {
  if (!cli_faults_.empty() && path.rfind("faults[", 0) == 0) {
    const size_t i = std::stoul(path.substr(7));
    return i < cli_fault_specs_.size() ? cli_fault_specs_[i] : "";
  }
  auto it = origin_.find(path);
  if (it != origin_.end()) return it->second;
  // A field left at its schema default: report the message that holds it.
  const auto dot = path.rfind('.');
  return dot == std::string::npos ? "" : origin(path.substr(0, dot));
}

}  // namespace rfdi
