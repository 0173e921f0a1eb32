/*---------------------------------------------------------------------------*\
Class
    Foam::couplingSettings

Description
    The entries of constant/couplingProperties (EXCHANGE.md, "Roles and
    names"), each checked, a missing one taking its value from
    couplingDefaults.H, the text the engine reads its defaults from too.

SourceFiles
    couplingSettings.C

\*---------------------------------------------------------------------------*/

#ifndef couplingSettings_H
#define couplingSettings_H

#include "fvMesh.H"

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{

//- Transport of the exchange
enum class couplingTransport { none, shm, file };

struct couplingSettings
{
    couplingTransport transport;

    //- Shared memory object /dev/shm/<channel> (CYLFLOW_CHANNEL overrides)
    word channel;

    //- File transport's folder, relative to the case
    fileName directory;

    //- Fluid time steps per coupling step
    label interval;

    //- Seconds to wait for the engine
    scalar timeout;

    //- Clamp of the imported gas volume fraction
    scalar alphaMin;

    //- Gas density (kg/m3): the solver is kinematic
    scalar rhoGas;

    //- Coupled cell velocity from the face fluxes (true) or pisoFoam's
    //  momentum correction (false): `cellVelocity`
    bool fluxVelocity;

    //- Read constant/couplingProperties (transport none if absent);
    //  FatalIOError naming the entry on a bad value
    static couplingSettings read(const fvMesh& mesh);
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace Foam

#endif

// ************************************************************************* //
