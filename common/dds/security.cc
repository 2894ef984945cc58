#include "common/dds/security.h"

#include <sys/stat.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace rfdi::dds {

namespace {

// Identity names are directory names inside the credentials directory: no path may come of one.
bool valid_identity(const std::string& n) {
  if (n.empty() || n.size() > 64) return false;
  for (const char c : n) {
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-')) return false;
  }
  return true;
}

std::string join(const std::string& dir, const std::string& name) {
  return !dir.empty() && dir.back() == '/' ? dir + name : dir + "/" + name;
}

// "" if `path` is a regular file this process can open for reading; else why not.
std::string unreadable(const std::string& path) {
  struct stat st {};
  if (stat(path.c_str(), &st) != 0) return std::strerror(errno);
  if (!S_ISREG(st.st_mode)) return "not a regular file";
  FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return std::strerror(errno);
  std::fclose(f);
  return "";
}

// Fast DDS takes the files as URIs; an absolute path keeps them valid whatever the working
// directory of the process is.
std::string file_uri(const std::string& path) {
  char buf[PATH_MAX];
  return "file://" + std::string(realpath(path.c_str(), buf) != nullptr ? buf : path.c_str());
}

}  // namespace

std::vector<SecurityFile> security_files(const Security& s) {
  const std::string id = join(s.dir, s.identity);
  const std::string of = " of identity '" + s.identity + "'";
  return {{join(s.dir, "identity_ca.pem"), "the identity CA's certificate"},
          {join(s.dir, "permissions_ca.pem"), "the permissions CA's certificate"},
          {join(s.dir, "governance.p7s"), "the signed governance"},
          {join(id, "cert.pem"), "the certificate" + of},
          {join(id, "key.pem"), "the private key" + of},
          {join(id, "permissions.p7s"), "the signed permissions" + of}};
}

std::string check_security(const Security& s) {
  if (!valid_identity(s.identity)) {
    return "security identity '" + s.identity + "': expected 1 to 64 of a-z 0-9 _ -";
  }
  struct stat st {};
  const std::string hint = " (the credentials directory; deploy/security/make-credentials.sh makes one)";
  if (stat(s.dir.c_str(), &st) != 0) return s.dir + ": " + std::strerror(errno) + hint;
  if (!S_ISDIR(st.st_mode)) return s.dir + ": not a directory" + hint;
  for (const auto& f : security_files(s)) {
    const std::string why = unreadable(f.path);
    if (!why.empty()) {
      return f.path + ": " + why + " (" + f.what + "; deploy/security/make-credentials.sh makes it)";
    }
  }
  return "";
}

void apply_security(const Security& s, eprosima::fastdds::dds::DomainParticipantQos& qos) {
  if (const std::string why = check_security(s); !why.empty()) throw SecurityError(why);
  const auto files = security_files(s);
  auto& props = qos.properties().properties();
  const auto set = [&](const std::string& name, const std::string& value) {
    props.emplace_back(name, value);
  };
  set("dds.sec.auth.plugin", "builtin.PKI-DH");
  set("dds.sec.auth.builtin.PKI-DH.identity_ca", file_uri(files[0].path));
  set("dds.sec.auth.builtin.PKI-DH.identity_certificate", file_uri(files[3].path));
  set("dds.sec.auth.builtin.PKI-DH.private_key", file_uri(files[4].path));
  set("dds.sec.access.plugin", "builtin.Access-Permissions");
  set("dds.sec.access.builtin.Access-Permissions.permissions_ca", file_uri(files[1].path));
  set("dds.sec.access.builtin.Access-Permissions.governance", file_uri(files[2].path));
  set("dds.sec.access.builtin.Access-Permissions.permissions", file_uri(files[5].path));
  set("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace rfdi::dds
