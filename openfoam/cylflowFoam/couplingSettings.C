#include "couplingSettings.H"
#include "IOdictionary.H"
#include "IStringStream.H"
#include "OSspecific.H"

// * * * * * * * * * * * * * * * Local Functions * * * * * * * * * * * * * * //

namespace
{

// The couplingProperties defaults, shared with the engine (couplingDefaults.H)
const char* const couplingDefaultsText =
#include "couplingDefaults.H"
;

} // End anonymous namespace


// * * * * * * * * * * * * * * * Member Functions  * * * * * * * * * * * * * //

Foam::couplingSettings Foam::couplingSettings::read(const fvMesh& mesh)
{
    // Every entry of couplingProperties is optional: a missing one takes
    // the value of couplingDefaults.H, which the engine reads too.
    IStringStream defaultsStream(couplingDefaultsText);
    const dictionary defaults(defaultsStream);

    couplingSettings s;
    s.transport = couplingTransport::none;
    s.channel = defaults.get<word>("channel");
    s.directory = defaults.get<fileName>("directory");
    s.interval = defaults.get<label>("interval");
    s.timeout = defaults.get<scalar>("timeout");
    s.alphaMin = defaults.get<scalar>("alphaMin");
    s.rhoGas = defaults.get<scalar>("rhoGas");
    s.fluxVelocity = false;

    IOobject io
    (
        "couplingProperties",
        mesh.time().constant(),
        mesh,
        IOobject::MUST_READ,
        IOobject::NO_WRITE,
        false
    );

    if (!io.typeHeaderOk<IOdictionary>(true))
    {
        Info<< "couplingHook: no constant/couplingProperties,"
            << " running without particles (transport none)" << nl << endl;
        return s;
    }

    const IOdictionary dict(io);

    const word transport
    (
        dict.getOrDefault<word>("transport", defaults.get<word>("transport"))
    );
    if (transport == "none")
    {
        Info<< "couplingHook: transport none, running without particles"
            << nl << endl;
        return s;
    }
    else if (transport == "shm")
    {
        s.transport = couplingTransport::shm;
        s.channel = dict.getOrDefault<word>("channel", s.channel);
    }
    else if (transport == "file")
    {
        s.transport = couplingTransport::file;
        s.directory = dict.getOrDefault<fileName>("directory", s.directory);
        if (s.directory.empty() || s.directory.isAbsolute())
        {
            FatalIOErrorInFunction(dict)
                << "entry directory: expected a directory relative to the"
                << " case, got \"" << s.directory << "\""
                << exit(FatalIOError);
        }
    }
    else
    {
        FatalIOErrorInFunction(dict)
            << "entry transport: expected none, shm or file, got "
            << transport << exit(FatalIOError);
    }

    // The orchestrator sets a unique channel per run
    const std::string envChannel(Foam::getEnv("CYLFLOW_CHANNEL"));
    if (!envChannel.empty())
    {
        s.channel = envChannel;
    }
    if
    (
        s.transport == couplingTransport::shm
     && (
            s.channel.empty() || s.channel.size() > 200
         || s.channel.find('/') != std::string::npos
        )
    )
    {
        FatalIOErrorInFunction(dict)
            << "entry channel (or CYLFLOW_CHANNEL): expected a shared memory"
            << " name of 1 to 200 characters without '/', got \""
            << s.channel << "\"" << exit(FatalIOError);
    }

    s.interval = dict.getOrDefault<label>("interval", s.interval);
    if (s.interval < 1)
    {
        FatalIOErrorInFunction(dict)
            << "entry interval: expected a number of time steps >= 1, got "
            << s.interval << exit(FatalIOError);
    }

    s.timeout = dict.getOrDefault<scalar>("timeout", s.timeout);
    if (!(s.timeout > 0))
    {
        FatalIOErrorInFunction(dict)
            << "entry timeout: expected seconds > 0, got " << s.timeout
            << exit(FatalIOError);
    }

    s.alphaMin = dict.getOrDefault<scalar>("alphaMin", s.alphaMin);
    if (!(s.alphaMin > 0 && s.alphaMin <= 1))
    {
        FatalIOErrorInFunction(dict)
            << "entry alphaMin: expected 0 < alphaMin <= 1, got "
            << s.alphaMin << exit(FatalIOError);
    }

    s.rhoGas = dict.getOrDefault<scalar>("rhoGas", s.rhoGas);
    if (!(s.rhoGas > 0))
    {
        FatalIOErrorInFunction(dict)
            << "entry rhoGas: expected a density > 0 (kg/m3), got "
            << s.rhoGas << exit(FatalIOError);
    }

    const word cellVelocity
    (
        dict.getOrDefault<word>
        (
            "cellVelocity",
            defaults.get<word>("cellVelocity")
        )
    );
    if (cellVelocity != "momentum" && cellVelocity != "flux")
    {
        FatalIOErrorInFunction(dict)
            << "entry cellVelocity: expected momentum or flux, got "
            << cellVelocity << exit(FatalIOError);
    }
    s.fluxVelocity = (cellVelocity == "flux");

    Info<< "couplingHook: transport " << transport;
    if (s.transport == couplingTransport::shm)
    {
        Info<< ", channel /" << s.channel;
    }
    else
    {
        Info<< ", directory " << s.directory;
    }
    Info<< ", interval " << s.interval << ", timeout " << s.timeout
        << " s, alphaMin " << s.alphaMin << ", rhoGas " << s.rhoGas
        << ", cellVelocity " << cellVelocity << nl << endl;

    return s;
}


// ************************************************************************* //
