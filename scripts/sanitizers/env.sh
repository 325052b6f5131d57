# Run-time options of the sanitizers, sourced by scripts/sanitize.sh (CMakePresets.json's test presets
# carry the same values for `ctest --preset`). Exported, so every program a test starts (spacemind,
# sm-sim, sm-vlm-standin, ...) inherits them; those programs are built with the same sanitizer.
#   halt_on_error=1     the first report ends the process with an error: a finding fails its test.
#   print_stacktrace=1  UBSan prints where (ASan and TSan always do).
#   detect_leaks=1      LeakSanitizer on at exit (the gcc default on x86_64, stated here): a leak in
#                       our code fails the test; lsan.supp names the vendor libraries' own.
# The suppression files hold entries for uninstrumented vendor libraries only, each with its reason.
sm_sanitizers_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# new_delete_type_mismatch=0: Fast DDS 2.9 itself (libfastrtps.so.2.9, not instrumented; Debian's
# build) allocates a 64-byte StatisticsReaderImpl and frees it with a 56-byte sized delete
# (~RTPSReader, on every DataReader deleted: both ends inside the library). ASan suppression files
# cannot name that kind of report, so the check is off for all code; the rest of ASan stays on.
export ASAN_OPTIONS="halt_on_error=1:print_stacktrace=1:detect_leaks=1:check_initialization_order=1:new_delete_type_mismatch=0:suppressions=${sm_sanitizers_dir}/asan.supp"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:suppressions=${sm_sanitizers_dir}/ubsan.supp"
export LSAN_OPTIONS="print_suppressions=0:suppressions=${sm_sanitizers_dir}/lsan.supp"
# second_deadlock_stack: both stacks of a lock-order inversion; history_size=4: older accesses
# are still known when a race is reported late (more memory).
export TSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:second_deadlock_stack=1:history_size=4:suppressions=${sm_sanitizers_dir}/tsan.supp"
