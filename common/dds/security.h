// DDS Security for a participant: Fast DDS 2.9's builtin plugins (authentication PKI-DH, access
// control Access-Permissions, cryptography AES-GCM-GMAC) configured from a credentials directory
// as deploy/security/make-credentials.sh makes it (README "Closed to strangers: DDS Security"):
//
//   DIR/identity_ca.pem, DIR/permissions_ca.pem, DIR/governance.p7s     shared by every identity
//   DIR/<identity>/cert.pem, key.pem, permissions.p7s                  one identity
//
// A service's identity is its name (plant, controller, ...); the console's is "operator" unless
// told otherwise.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

namespace rfdi::dds {

struct Security {
  std::string dir;       // the credentials directory; "" = no security
  std::string identity;  // a name in it
  [[nodiscard]] bool on() const { return !dir.empty(); }
};

// A credentials file missing or unreadable, or an identity name that cannot be one: bad input
// (the services exit 2 on std::invalid_argument), found before any participant exists.
class SecurityError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct SecurityFile {
  std::string path;
  std::string what;  // "the identity CA's certificate", "the private key of identity 'plant'", ...
};

// Every file a participant with `s` reads, in the order they are checked.
[[nodiscard]] std::vector<SecurityFile> security_files(const Security& s);

// "" if the identity name is valid and every file of security_files(s) is a regular file this
// process can read; otherwise what is wrong with the first that is not, naming it.
[[nodiscard]] std::string check_security(const Security& s);

// Sets the Fast DDS security properties of `s` on `qos` (the plugins, and "file:" URIs of its
// files). Throws SecurityError if check_security(s) finds a problem.
void apply_security(const Security& s, eprosima::fastdds::dds::DomainParticipantQos& qos);

}  // namespace rfdi::dds
