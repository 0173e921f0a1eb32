#include "exchangeIO.H"
#include "OStringStream.H"

#include <algorithm>
#include <cerrno>

#include <climits>
#include <cstdint>
#include <ctime>

#include <fcntl.h>
#include <linux/futex.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

static_assert
(
    __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__,
    "the futex word is the low half of a 64-bit counter: little-endian hosts"
);

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{
namespace cylflowExchange
{

// NUL-terminated text field of the header, truncated to fit
void putText
(
    unsigned char* base,
    const std::size_t off,
    const std::size_t bytes,
    const std::string& text
)
{
    const std::size_t n = std::min(text.size(), bytes - 1);
    std::memset(base + off, 0, bytes);
    std::memcpy(base + off, text.data(), n);
}

std::string getText
(
    const unsigned char* base,
    const std::size_t off,
    const std::size_t bytes
)
{
    const char* s = reinterpret_cast<const char*>(base + off);
    return std::string(s, strnlen(s, bytes));
}

void futexWake(unsigned char* base, const std::size_t off)
{
    // Not FUTEX_PRIVATE: the waiter is another process.
    ::syscall(SYS_futex, base + off, FUTEX_WAKE, INT_MAX, nullptr, nullptr, 0);
}

void futexWait
(
    const unsigned char* base,
    const std::size_t off,
    const std::uint64_t seen,
    const long nanoseconds
)
{
    struct timespec ts;
    ts.tv_sec = nanoseconds/1000000000L;
    ts.tv_nsec = nanoseconds%1000000000L;
    // Returns at a wake-up, at the time-out, or at once (EAGAIN) if the word
    // no longer holds the value seen; the caller tests the counter itself.
    ::syscall
    (
        SYS_futex,
        base + off,
        FUTEX_WAIT,
        static_cast<std::uint32_t>(seen),
        &ts,
        nullptr,
        0
    );
}

std::string errnoText(const std::string& what)
{
    return what + ": " + std::strerror(errno);
}

// Write a file as NAME.tmp, fsync, rename to NAME (EXCHANGE.md file transport)
std::string writeAtomic
(
    const std::string& path,
    const unsigned char* header,
    const double* block,
    const std::size_t blockDoubles
)
{
    const std::string tmpPath = path + ".tmp";

    const int fd = ::open(tmpPath.c_str(), O_WRONLY|O_CREAT|O_TRUNC, 0644);
    if (fd < 0)
    {
        return errnoText("cannot create " + tmpPath);
    }

    struct part { const void* data; std::size_t bytes; };
    const part parts[2] =
    {
        {header, headerBytes},
        {block, blockDoubles*sizeof(double)}
    };

    for (const part& pt : parts)
    {
        const char* p = static_cast<const char*>(pt.data);
        std::size_t left = pt.bytes;
        while (left > 0)
        {
            const ssize_t n = ::write(fd, p, left);
            if (n < 0)
            {
                if (errno == EINTR) continue;
                const std::string msg = errnoText("cannot write " + tmpPath);
                ::close(fd);
                return msg;
            }
            p += n;
            left -= static_cast<std::size_t>(n);
        }
    }

    if (::fsync(fd) != 0)
    {
        const std::string msg = errnoText("cannot fsync " + tmpPath);
        ::close(fd);
        return msg;
    }
    ::close(fd);

    if (::rename(tmpPath.c_str(), path.c_str()) != 0)
    {
        return errnoText("cannot rename " + tmpPath + " to " + path);
    }

    return std::string();
}

// Read a whole file; false if it cannot be opened or read. The size is
// known beforehand (fstat), so the bytes go straight into the vector, whose
// storage a caller that reuses it keeps from one call to the next.
bool readWhole(const std::string& path, std::vector<unsigned char>& bytes)
{
    const int fd = ::open(path.c_str(), O_RDONLY);
    if (fd < 0)
    {
        return false;
    }

    struct stat st;
    if (::fstat(fd, &st) != 0)
    {
        ::close(fd);
        return false;
    }

    // One byte more than the size, so that the read that finds the end has
    // room; a file that grew meanwhile still is read to its end
    std::size_t got = 0;
    bytes.resize(static_cast<std::size_t>(st.st_size) + 1);
    for (;;)
    {
        if (got == bytes.size())
        {
            bytes.resize(2*bytes.size());
        }
        const ssize_t n = ::read(fd, bytes.data() + got, bytes.size() - got);
        if (n < 0)
        {
            if (errno == EINTR) continue;
            ::close(fd);
            return false;
        }
        if (n == 0) break;
        got += static_cast<std::size_t>(n);
    }
    ::close(fd);
    bytes.resize(got);
    return true;
}


// Is the process alive? kill(pid, 0) fails with ESRCH only if it is gone
bool alive(const std::uint32_t pid)
{
    return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH;
}

std::string thisHost()
{
    char name[hostnameBytes] = {};
    ::gethostname(name, sizeof(name) - 1);
    return std::string(name);
}

std::string str(const double x)
{
    OStringStream os;
    os.precision(17);
    os << x;
    return os.str();
}


std::string str(const std::uint64_t x)
{
    return std::to_string(x);
}


} // End namespace cylflowExchange
} // End namespace Foam

// ************************************************************************* //
