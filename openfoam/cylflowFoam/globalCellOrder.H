/*---------------------------------------------------------------------------*\
Class
    Foam::globalCellOrder

Description
    The exchange's cell order (EXCHANGE.md: the undecomposed mesh's cell
    numbering) and the moves of per-cell fields between it and the ranks'
    own cells. Serial runs are already in that order (a plain copy);
    decomposed runs map the master's gathered cells through
    cellProcAddressing, which must be a permutation of the global cells.

SourceFiles
    globalCellOrder.C

\*---------------------------------------------------------------------------*/

#ifndef globalCellOrder_H
#define globalCellOrder_H

#include "fvMesh.H"
#include "globalIndex.H"

#include <string>

// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

namespace Foam
{

class globalCellOrder
{
    // Private data

        //- Offsets of the ranks' cells in processor order
        globalIndex procCells_;

        //- Master: global cell index of each cell in processor order
        labelList procToGlobal_;

        //- Global cell count
        label nGlobal_;

        //- Master: why cellProcAddressing is not a permutation, or empty
        std::string error_;

        //- Master: global-order buffers of a decomposed run, kept for
        //  their memory
        mutable List<scalar> scalarBuffer_;
        mutable List<vector> vectorBuffer_;


    // Private Member Functions

        List<scalar>& buffer(const scalar*) const
        {
            return scalarBuffer_;
        }

        List<vector>& buffer(const vector*) const
        {
            return vectorBuffer_;
        }


public:

    // Constructors

        //- Read the order of a decomposed run (cellProcAddressing: a
        //  FatalError on all ranks when it is missing on one); serial:
        //  the mesh's own
        explicit globalCellOrder(const fvMesh& mesh);


    // Member Functions

        //- Global cell count
        label size() const
        {
            return nGlobal_;
        }

        //- Master: why the addressing is not a permutation of the global
        //  cells, or empty (the caller stops all ranks on it)
        const std::string& error() const
        {
            return error_;
        }

        //- Gather a local field into a global-order array of doubles,
        //  components interleaved (master only; nullptr elsewhere)
        template<class Type>
        void gather(const UList<Type>& local, double* dst) const;

        //- Scatter a global-order array of doubles (master) to the ranks of
        //  a decomposed run (serial runs copy the block themselves)
        template<class Type>
        void scatter(const double* src, UList<Type>& local) const;
};


// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

} // End namespace Foam

#endif

// ************************************************************************* //
