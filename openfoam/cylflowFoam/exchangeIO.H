/*---------------------------------------------------------------------------*\
Namespace
    Foam::cylflowExchange

Description
    Low-level input/output of the cylflow exchange (EXCHANGE.md): unaligned
    header fields, the acquire/release header counters of the shared
    segment, atomic file writes (tmp + fsync + rename) and process liveness.

SourceFiles
    exchangeIO.C

\*---------------------------------------------------------------------------*/

#ifndef exchangeIO_H
#define exchangeIO_H

#include "exchangeLayout.H"

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{
namespace cylflowExchange
{

//- Plain (non-atomic) header access; the header fields are unaligned
//  for their types in general, so they are copied bytewise
template<class T>
inline void put(unsigned char* base, const std::size_t off, const T value)
{
    std::memcpy(base + off, &value, sizeof(T));
}

//- Plain read of a header field
template<class T>
inline T get(const unsigned char* base, const std::size_t off)
{
    T value;
    std::memcpy(&value, base + off, sizeof(T));
    return value;
}

// Atomic header counters of the shared segment (EXCHANGE.md: acquire loads,
// release stores). wmake compiles C++11 (no std::atomic_ref), so the GCC
// __atomic builtins act on the naturally aligned words of the mapping
// (offsets 24, 32: 8-byte aligned; 40, 44: 4-byte aligned).

//- Acquire load of a 64-bit header counter
inline std::uint64_t loadAcquire64
(
    const unsigned char* base,
    const std::size_t off
)
{
    return __atomic_load_n
    (
        reinterpret_cast<const std::uint64_t*>(base + off),
        __ATOMIC_ACQUIRE
    );
}

//- Acquire load of a 32-bit header counter
inline std::uint32_t loadAcquire32
(
    const unsigned char* base,
    const std::size_t off
)
{
    return __atomic_load_n
    (
        reinterpret_cast<const std::uint32_t*>(base + off),
        __ATOMIC_ACQUIRE
    );
}

//- Release store of a 64-bit header counter
inline void storeRelease64
(
    unsigned char* base,
    const std::size_t off,
    const std::uint64_t value
)
{
    __atomic_store_n
    (
        reinterpret_cast<std::uint64_t*>(base + off),
        value,
        __ATOMIC_RELEASE
    );
}

//- Wake every process waiting in futexWait on the low 32 bits of the
//  64-bit header counter at base + off (EXCHANGE.md: "Waiting"; a
//  little-endian host: the low half is the first 4 bytes)
void futexWake(unsigned char* base, const std::size_t off);

//- Wait at most the given time while the low 32 bits of the 64-bit header
//  counter at base + off still equal the low 32 bits of seen (futex(2) on
//  the shared mapping: the peer's futexWake ends the wait at once)
void futexWait
(
    const unsigned char* base,
    const std::size_t off,
    const std::uint64_t seen,
    const long nanoseconds
);

//- Release store of a 32-bit header counter
inline void storeRelease32
(
    unsigned char* base,
    const std::size_t off,
    const std::uint32_t value
)
{
    __atomic_store_n
    (
        reinterpret_cast<std::uint32_t*>(base + off),
        value,
        __ATOMIC_RELEASE
    );
}

//- Set a NUL-terminated text field of the header, truncated to fit
void putText
(
    unsigned char* base,
    const std::size_t off,
    const std::size_t bytes,
    const std::string& text
);

//- A NUL-terminated text field of the header
std::string getText
(
    const unsigned char* base,
    const std::size_t off,
    const std::size_t bytes
);

//- A number for the messages (17 significant digits)
std::string str(const double x);
std::string str(const std::uint64_t x);

//- what + ": " + strerror(errno)
std::string errnoText(const std::string& what);

//- Write header + block as path.tmp, fsync, rename to path; error text or
//  empty
std::string writeAtomic
(
    const std::string& path,
    const unsigned char* header,
    const double* block,
    const std::size_t blockDoubles
);

//- Read a whole file; false if it cannot be opened or read
bool readWhole(const std::string& path, std::vector<unsigned char>& bytes);

//- Is the process alive? kill(pid, 0) fails with ESRCH only if it is gone
bool alive(const std::uint32_t pid);

//- Host name of this process
std::string thisHost();

} // End namespace cylflowExchange
} // End namespace Foam

#endif

// ************************************************************************* //
