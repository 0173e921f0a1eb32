#include "exchangeTransport.H"
#include "exchangeIO.H"
#include "shmTransport.H"
#include "fileTransport.H"

#include <cstdlib>
#include <thread>

#include <sys/mman.h>
#include <unistd.h>

// * * * * * * * * * * * * * * * Local Functions * * * * * * * * * * * * * * //

namespace
{

namespace ex = Foam::cylflowExchange;

// Last will: if the process exits (FatalError) with the transport open,
// tell the engine through the header or the status file and unlink the
// segment. Only plain data is touched, so it is safe inside std::exit.
struct lastWillData
{
    bool armed = false;
    bool registered = false;
    unsigned char* segment = nullptr;
    std::string shmName;
    std::string statusFile;
    std::vector<unsigned char> header;
};

lastWillData lastWill;

void writeLastWill()
{
    if (!lastWill.armed)
    {
        return;
    }
    lastWill.armed = false;

    const std::string msg =
        "cylflowFoam stopped with an error (see its log)";

    if (lastWill.segment)
    {
        if
        (
            ex::get<std::uint32_t>(lastWill.segment, ex::offset::solverStatus)
         != ex::error
        )
        {
            ex::putText
            (
                lastWill.segment, ex::offset::message, ex::messageBytes, msg
            );
            ex::storeRelease32
            (
                lastWill.segment, ex::offset::solverStatus, ex::error
            );
        }
        ::shm_unlink(lastWill.shmName.c_str());
    }
    else if (!lastWill.statusFile.empty() && !lastWill.header.empty())
    {
        unsigned char* h = lastWill.header.data();
        if (ex::get<std::uint32_t>(h, ex::offset::solverStatus) != ex::error)
        {
            ex::putText(h, ex::offset::message, ex::messageBytes, msg);
            ex::put<std::uint32_t>(h, ex::offset::solverStatus, ex::error);
            ex::put<std::uint64_t>(h, ex::offset::totalBytes, ex::headerBytes);
            ex::writeAtomic(lastWill.statusFile, h, nullptr, 0);
        }
    }
}

} // End anonymous namespace


// * * * * * * * * * * * * * Protected Member Functions  * * * * * * * * * * //

void Foam::exchangeTransport::putScalars
(
    unsigned char* h,
    const exportScalars& s
)
{
    ex::put<std::uint64_t>(h, ex::offset::step, s.step);
    ex::put<double>(h, ex::offset::time, s.time);
    ex::put<double>(h, ex::offset::dt, s.dt);
    ex::put<std::uint32_t>(h, ex::offset::interval, s.interval);
    ex::put<double>(h, ex::offset::couplingDt, s.couplingDt);
    ex::put<double>(h, ex::offset::endTime, s.endTime);
    putTimeFields(h, s.time, s.flags, s.timeName);
}


void Foam::exchangeTransport::putTimeFields
(
    unsigned char* h,
    const double time,
    const std::uint32_t flags,
    const std::string& timeName
)
{
    ex::put<double>(h, ex::offset::time, time);
    ex::put<std::uint32_t>(h, ex::offset::flags, flags);
    ex::putText(h, ex::offset::timeName, ex::timeNameBytes, timeName);
}


void Foam::exchangeTransport::armLastWill
(
    unsigned char* segment,
    const std::string& shmName,
    const std::string& statusFile,
    const std::vector<unsigned char>& header
)
{
    lastWill.segment = segment;
    lastWill.shmName = shmName;
    lastWill.statusFile = statusFile;
    lastWill.header = header;
    lastWill.armed = true;
    if (!lastWill.registered)
    {
        std::atexit(writeLastWill);
        lastWill.registered = true;
    }
}


void Foam::exchangeTransport::updateLastWill
(
    const std::vector<unsigned char>& header
)
{
    lastWill.header = header;
}


void Foam::exchangeTransport::disarmLastWill()
{
    lastWill.armed = false;
    lastWill.segment = nullptr;
}


// * * * * * * * * * * * * * * * * Constructors  * * * * * * * * * * * * * * //

Foam::exchangeTransport::exchangeTransport
(
    const couplingSettings& settings,
    const Time& runTime,
    const std::uint64_t nCells
)
:
    header_(ex::headerBytes, 0),
    nCells_(nCells),
    hostname_(ex::thisHost())
{
    unsigned char* h = header_.data();
    ex::put<std::uint32_t>(h, ex::offset::headerBytes, ex::headerBytes);
    ex::put<std::uint64_t>(h, ex::offset::nCells, nCells);
    ex::put<std::uint32_t>(h, ex::offset::solverStatus, ex::running);
    ex::put<std::uint32_t>(h, ex::offset::solverPid, ::getpid());
    ex::put<std::uint32_t>(h, ex::offset::interval, settings.interval);
    ex::put<double>(h, ex::offset::rhoGas, settings.rhoGas);
    ex::put<double>(h, ex::offset::dt, runTime.deltaTValue());
    ex::put<double>
    (
        h, ex::offset::couplingDt, settings.interval*runTime.deltaTValue()
    );
    ex::put<double>(h, ex::offset::time, runTime.value());
    ex::put<double>(h, ex::offset::endTime, runTime.endTime().value());
    ex::putText(h, ex::offset::hostname, ex::hostnameBytes, hostname_);
}


std::unique_ptr<Foam::exchangeTransport> Foam::exchangeTransport::New
(
    const couplingSettings& settings,
    const Time& runTime,
    const std::uint64_t nCells
)
{
    if (settings.transport == couplingTransport::shm)
    {
        return std::unique_ptr<exchangeTransport>
        (
            new shmTransport(settings, runTime, nCells)
        );
    }
    return std::unique_ptr<exchangeTransport>
    (
        new fileTransport(settings, runTime, nCells)
    );
}


// * * * * * * * * * * * * * * * Member Functions  * * * * * * * * * * * * * //

Foam::exchangeTransport::waited Foam::exchangeTransport::waitForImport
(
    const label index,
    const scalar timeout,
    std::string& message
) const
{
    typedef std::chrono::steady_clock clock;

    // EXCHANGE.md: spin about 1000 times, then pause from 1 us doubling to
    // the transport's cap; look at the peer every 100 ms
    const std::chrono::milliseconds checkEvery(100);
    const std::chrono::duration<double> limit(timeout);

    clock::time_point lastChange = clock::now();
    clock::time_point lastCheck = lastChange;
    std::chrono::microseconds sleep(1);
    label spins = 0;

    peerState last;
    bool haveLast = readPeer(last);

    for (;;)
    {
        if (importReady(index))
        {
            return waited::ready;
        }

        if (spins < 1000)
        {
            ++spins;
            continue;
        }

        pause(sleep);
        sleep = std::min(2*sleep, maxPause());

        const clock::time_point now = clock::now();
        if (now - lastCheck < checkEvery)
        {
            continue;
        }
        lastCheck = now;

        peerState peer;
        if (readPeer(peer))
        {
            if (peer.status == ex::error)
            {
                // The import may have been published just before the error
                if (importReady(index))
                {
                    return waited::ready;
                }
                message = "the particle engine failed: " + peer.message;
                return waited::failed;
            }
            if (peer.status == ex::done)
            {
                return importReady(index) ? waited::ready : waited::peerDone;
            }
            if
            (
                peer.pid != 0 && peer.hostname == hostname_
             && !ex::alive(peer.pid)
            )
            {
                if (importReady(index))
                {
                    return waited::ready;
                }
                message = "peer died: the particle engine (pid "
                    + std::to_string(peer.pid) + ") is gone";
                return waited::failed;
            }
            if
            (
                !haveLast || peer.status != last.status
             || peer.pid != last.pid
            )
            {
                lastChange = now;
            }
            last = peer;
            haveLast = true;
        }

        if (now - lastChange > limit)
        {
            message = "no answer from the engine within "
                + ex::str(timeout) + " s (coupling step "
                + std::to_string(index) + ")";
            return waited::failed;
        }
    }
}


// ************************************************************************* //
