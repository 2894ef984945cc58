// Sanitized builds only (RFDI_SANITIZE), linked into every program that uses Fast DDS.
//
// Fast DDS 2.9.1's RTPSWriter::~RTPSWriter and RTPSReader::~RTPSReader free the endpoint's
// statistics block, allocated as a derived type (88 bytes for a writer, 64 for a reader), through
// a pointer to its base without a virtual destructor: the sized operator delete is given the
// base's 56 bytes, and AddressSanitizer reports new-delete-type-mismatch whenever an endpoint is
// deleted. The allocator frees the whole block all the same (it knows its size), so nothing is
// lost or corrupted; the fault is the library's, and the installed library is the one we use.
//
// AddressSanitizer's suppression file cannot name this report: its kinds (interceptor_name,
// interceptor_via_fun, interceptor_via_lib, odr_violation) apply to interceptors and globals,
// and the allocator's size check consults none of them. ASAN_OPTIONS=new_delete_type_mismatch=0
// would switch the check off for our own code too. So the sized operator delete is replaced here:
// a call made from inside one of those two destructors (their code, found by their symbols in the
// loaded library) frees through the unsized operator delete, which has no size to check; every
// other call goes to the sanitizer's sized operator delete unchanged, checked as before.
#include <dlfcn.h>
#include <link.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>

namespace {

struct CodeRange {
  uintptr_t begin = 0, end = 0;
  bool contains(uintptr_t pc) const { return pc >= begin && pc < end; }
};

// The code of a function exported by a loaded library; empty if there is none.
CodeRange code_of(const char* symbol) {
  void* f = dlsym(RTLD_DEFAULT, symbol);
  Dl_info info{};
  void* entry = nullptr;
  if (f == nullptr || dladdr1(f, &info, &entry, RTLD_DL_SYMENT) == 0 || entry == nullptr) return {};
  const auto* sym = static_cast<const ElfW(Sym)*>(entry);
  const auto begin = reinterpret_cast<uintptr_t>(f);
  return {begin, begin + sym->st_size};
}

using SizedDelete = void (*)(void*, std::size_t) noexcept;

struct Routes {
  SizedDelete sanitizer = reinterpret_cast<SizedDelete>(dlsym(RTLD_NEXT, "_ZdlPvm"));
  // The base-object destructors (the complete-object ones are aliases of them):
  // eprosima::fastrtps::rtps::RTPSWriter::~RTPSWriter() and RTPSReader::~RTPSReader().
  CodeRange writer_dtor = code_of("_ZN8eprosima8fastrtps4rtps10RTPSWriterD2Ev");
  CodeRange reader_dtor = code_of("_ZN8eprosima8fastrtps4rtps10RTPSReaderD2Ev");
};

}  // namespace

// Only the sized form is replaced; the unsized one stays the sanitizer's, as it should.
#pragma GCC diagnostic ignored "-Wsized-deallocation"
void operator delete(void* p, std::size_t size) noexcept {
  static const Routes routes;
  if (routes.sanitizer == nullptr) {
    // Not a sanitized program: the check this file narrows does not exist here.
    static const char msg[] = "fastdds_delete.cc: no sanitizer's operator delete to forward to\n";
    (void)!write(2, msg, sizeof msg - 1);
    std::abort();
  }
  const auto caller = reinterpret_cast<uintptr_t>(__builtin_return_address(0));
  if (routes.writer_dtor.contains(caller) || routes.reader_dtor.contains(caller)) {
    ::operator delete(p);
  } else {
    routes.sanitizer(p, size);
  }
}
