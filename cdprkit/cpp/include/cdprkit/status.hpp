// Solve statuses: the one table of their names, what each proves and whether it certifies.
// Python reads this table through the bindings (cdprkit._core.Status, STATUS_NAMES,
// CERTIFYING_STATUSES); docs/interval.md explains each status in full.
#pragma once

#include <cstddef>

namespace cdprkit {

enum class Status { unique, multiple, none, undecided, invalid_input, inconsistent };

struct StatusInfo {
    Status status;
    const char* name;
    bool certifies;       // a proven statement about the searched region
    const char* meaning;  // one line; the full statement is in docs/interval.md
};

// In enum order: status_table[int(s)].status == s.
inline constexpr StatusInfo status_table[] = {
    {Status::unique, "unique", true, "exactly one pose in the searched region fits the lengths (proven)"},
    {Status::multiple, "multiple", true, "two or more poses fit, each proven in its own disjoint box"},
    {Status::none, "none", true, "no pose in the searched region fits the lengths (proven)"},
    {Status::undecided, "undecided", false, "a limit was reached or some boxes could be neither proven nor excluded"},
    {Status::invalid_input, "invalid_input", false, "the lengths were rejected (NaN, infinite, negative, wrong count)"},
    {Status::inconsistent, "inconsistent", true,
     "with a tolerance (enclose): no pose in the searched pose box fits the lengths within it (proven)"},
};
inline constexpr std::size_t status_count = sizeof(status_table) / sizeof(status_table[0]);

constexpr bool table_in_enum_order() {
    for (std::size_t i = 0; i < status_count; ++i)
        if (static_cast<std::size_t>(status_table[i].status) != i) return false;
    return true;
}
static_assert(table_in_enum_order(), "status_table must list the statuses in enum order");

inline const StatusInfo& status_info(Status s) { return status_table[static_cast<std::size_t>(s)]; }
inline const char* status_name(Status s) { return status_info(s).name; }

}  // namespace cdprkit
