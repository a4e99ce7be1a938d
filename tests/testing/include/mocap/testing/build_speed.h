// Whether this test binary is a sanitizer build, which runs several times
// slower: tests that pace emulated devices in wall time then allow the
// pipeline to fall behind (it drops and counts frames, as live).
#pragma once

namespace mocap::testing {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kSanitizerBuild = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
inline constexpr bool kSanitizerBuild = true;
#else
inline constexpr bool kSanitizerBuild = false;
#endif
#else
inline constexpr bool kSanitizerBuild = false;
#endif

}  // namespace mocap::testing
