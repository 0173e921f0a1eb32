// Pressure from the continuity equation, Eq. 1:
//   ddt(alpha) + div(alphaf phiGas) = 0,
// with U = HbyA - alpha rAU grad(p) from Eq. 2 (the pressure force is
// -alpha grad p), i.e. phiGas = phiHbyA - interpolate(alpha rAU) snGrad(p)|Sf|.

volScalarField rAU(1.0/UEqn.A());

// Coefficient of grad(p) in the velocity correction (the alpha of -alpha
// grad p in Eq. 2); equals rAU when alpha = 1
volScalarField rAUalpha("rAUalpha", alpha*rAU);

volVectorField HbyA(constrainHbyA(rAU*UEqn.H(), U, p));

// Flux of HbyA with the temporal correction of the old-time flux; the old
// part of fvm::ddt(alpha, U) carries alpha.oldTime()
surfaceScalarField phiHbyA
(
    "phiHbyA",
    fvc::flux(HbyA)
  + fvc::interpolate(rAU*alpha.oldTime())*fvc::ddtCorr(U, phiGas)
);

adjustPhi(phiHbyA, U, p);

// Update the pressure BCs to ensure flux consistency
constrainPressure(p, U, phiHbyA, rAUalpha);

// Non-orthogonal pressure corrector loop
// Face coefficient of the pressure Laplacian. Coupled: the harmonic mean
// of alpha^2 rAU over the two cells (series resistances, Patankar 1980,
// Numerical Heat Transfer and Fluid Flow, sec. 4.2-4), because at a bed's
// edge the linear mean is dominated by the free gas cell, whose mobility is
// orders above the bed's, and the half-cell of bed next to the face lost
// most of its pressure drop (measured: 4.8 Pa instead of 10.8 Pa above a
// distributor plate). Where alpha and rAU vary smoothly both means agree.
// Without particles: pisoFoam's coefficient (bitwise identity).
tmp<surfaceScalarField> tDp
(
    coupling.active()
  ? 1.0/fvc::interpolate(1.0/(alpha*rAUalpha))
  : alphaf*fvc::interpolate(rAUalpha)
);
const surfaceScalarField& Dp = tDp();

while (piso.correctNonOrthogonal())
{
    // Pressure corrector

    fvScalarMatrix pEqn
    (
        fvm::laplacian(Dp, p)
     ==
        fvc::ddt(alpha) + fvc::div(alphaf*phiHbyA)
    );

    pEqn.setReference(pRefCell, pRefValue);

    pEqn.solve(mesh.solver(p.select(piso.finalInnerIter())));

    if (piso.finalNonOrthogonalIter())
    {
        phiGas = phiHbyA - pEqn.flux()/alphaf;
    }
}

phi = alphaf*phiGas;

#include "alphaContinuityErrs.H"

if (coupling.fluxVelocity())
{
    // `cellVelocity flux;` (couplingProperties; default momentum, below).
    // The cell velocity from the face fluxes: U = reconstruct(alphaf phiGas)
    // / alpha. Where Ksl jumps (the edges of a bed) the cell-centred
    // gradient of the momentum form below averages the bed's steep pressure
    // gradient with the weak one beside it, and the cell velocity that the
    // particles see came out 35 % low in the first bed layer and twice the
    // superficial velocity in the layer below (packed-bed test of
    // tests/coupled_bed.rs); the flux form gives the interstitial velocity
    // that carries the mass flux, exact for the one-dimensional bed. It is
    // the face-momentum idea of OpenFOAM's Euler-Euler solvers
    // (twoPhaseEulerFoam, faceMomentum) taken to the volume flux.
    //
    // The least squares inv(sum Sf Sf/|Sf|) & sum Sf phi/|Sf| is done cell
    // by cell here, not with fvc::reconstruct: that inverts its tensor
    // field with OpenFOAM's test for 1-D/2-D meshes judged on the first
    // cell alone, which gave a cell of the riser's O-grid U_y = 2090 m/s
    // where the least squares of its six fluxes is -4.5 m/s. The empty
    // directions of a 1-D/2-D mesh (no faces, a zero row) get a unit
    // diagonal, so their component comes out zero.
    symmTensor emptyD(Zero);
    const Vector<label>& geomD = mesh.geometricD();
    if (geomD.x() < 0) { emptyD.xx() = 1; }
    if (geomD.y() < 0) { emptyD.yy() = 1; }
    if (geomD.z() < 0) { emptyD.zz() = 1; }
    const volSymmTensorField::Internal SfSf
    (
        fvc::surfaceSum(sqr(mesh.Sf())/mesh.magSf())().internalField()
    );
    const volVectorField::Internal SfPhi
    (
        fvc::surfaceSum(mesh.Sf()/mesh.magSf()*phi)().internalField()
    );
    vectorField& Uc = U.primitiveFieldRef();
    forAll(Uc, celli)
    {
        Uc[celli] = (inv(SfSf[celli] + emptyD) & SfPhi[celli])/alpha[celli];
    }
}
else
{
    // pisoFoam's velocity correction: the default, and the bitwise identity
    // without particles. The flux form above ran the coupled riser of
    // foam_case for 460 steps, then k-epsilon diverged (a cell velocity
    // from fluxes alone is not damped by the momentum equation on the
    // O-grid's skewed cells), so it is the choice for beds, not the default.
    U = HbyA - rAUalpha*fvc::grad(p);
}
U.correctBoundaryConditions();
fvOptions.correct(U);
