#include "malloc_counter.hpp"

#include <cstdlib>

#if defined(__SANITIZE_ADDRESS__)
#define SAFETELEOP_MALLOC_COUNTER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SAFETELEOP_MALLOC_COUNTER_ASAN 1
#endif
#endif

namespace {
thread_local std::size_t t_mallocs = 0;
thread_local bool t_counting = false;
void count() noexcept {
  if (t_counting) ++t_mallocs;
}
}  // namespace

#ifdef SAFETELEOP_MALLOC_COUNTER_ASAN
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*,
                                                                             std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void on_malloc(const volatile void*, std::size_t) { count(); }
void on_free(const volatile void*) {}
const bool g_hooked = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free) != 0;
}  // namespace
#else
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* malloc(std::size_t size) noexcept {
  count();
  return __libc_malloc(size);
}
void* calloc(std::size_t count_, std::size_t size) noexcept {
  count();
  return __libc_calloc(count_, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  count();
  return __libc_realloc(p, size);
}
}
#endif

namespace safeteleop::testing {
MallocScope::MallocScope() noexcept : start_(t_mallocs), was_enabled_(t_counting) {
#ifdef SAFETELEOP_MALLOC_COUNTER_ASAN
  (void)g_hooked;
#endif
  t_counting = true;
}
MallocScope::~MallocScope() { t_counting = was_enabled_; }
std::size_t MallocScope::mallocs() const noexcept { return t_mallocs - start_; }
}  // namespace safeteleop::testing
