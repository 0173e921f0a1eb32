#include "globalCellOrder.H"
#include "labelIOList.H"

#include <cstring>
#include <vector>

// * * * * * * * * * * * * * * * * Constructors  * * * * * * * * * * * * * * //

Foam::globalCellOrder::globalCellOrder(const fvMesh& mesh)
:
    procCells_(mesh.nCells()),
    procToGlobal_(),
    nGlobal_(returnReduce(mesh.nCells(), sumOp<label>())),
    error_(),
    scalarBuffer_(),
    vectorBuffer_()
{
    labelList addressing(identity(mesh.nCells()));

    if (Pstream::parRun())
    {
        IOobject io
        (
            "cellProcAddressing",
            mesh.facesInstance(),
            polyMesh::meshSubDir,
            mesh,
            IOobject::MUST_READ,
            IOobject::NO_WRITE,
            false
        );

        const bool found = io.typeHeaderOk<labelIOList>(true);
        if (!returnReduce(found, andOp<bool>()))
        {
            FatalErrorInFunction
                << "couplingHook needs the global cell order of the"
                << " decomposed mesh: " << io.objectPath()
                << " is missing on some rank (run decomposePar)"
                << exit(FatalError);
        }
        addressing = labelIOList(io);
    }

    procCells_.gather(addressing, procToGlobal_);

    // The addressing must be a permutation of the global cells
    std::string& message = error_;
    if (Pstream::master())
    {
        if (procToGlobal_.size() != nGlobal_)
        {
            message = "cellProcAddressing: "
                + std::to_string(procToGlobal_.size()) + " entries for "
                + std::to_string(nGlobal_) + " cells";
        }
        std::vector<bool> seen(nGlobal_, false);
        forAll(procToGlobal_, j)
        {
            const label g = procToGlobal_[j];
            if (message.empty() && (g < 0 || g >= nGlobal_ || seen[g]))
            {
                message = "cellProcAddressing is not a permutation of the"
                    " global cells (entry " + std::to_string(j) + ")";
            }
            if (g >= 0 && g < nGlobal_)
            {
                seen[g] = true;
            }
        }
    }
}


// * * * * * * * * * * * * * * * Member Functions  * * * * * * * * * * * * * //

template<class Type>
void Foam::globalCellOrder::gather
(
    const UList<Type>& local,
    double* dst
) const
{
    constexpr direction nCmpt = pTraits<Type>::nComponents;
    static_assert
    (
        sizeof(Type) == nCmpt*sizeof(double),
        "a field value is its components, back to back"
    );

    if (!Pstream::parRun())
    {
        // Serial: the global order is the mesh's, and a field's components
        // are interleaved x y z as in the exchange
        std::memcpy(dst, local.cdata(), sizeof(Type)*local.size());
        return;
    }

    List<Type>& all = buffer(static_cast<const Type*>(nullptr));
    procCells_.gather(local, all);

    if (Pstream::master())
    {
        forAll(all, j)
        {
            const std::size_t g = procToGlobal_[j];
            for (direction c = 0; c < nCmpt; ++c)
            {
                dst[nCmpt*g + c] = component(all[j], c);
            }
        }
    }
}


template<class Type>
void Foam::globalCellOrder::scatter
(
    const double* src,
    UList<Type>& local
) const
{
    constexpr direction nCmpt = pTraits<Type>::nComponents;
    static_assert
    (
        sizeof(Type) == nCmpt*sizeof(double),
        "a field value is its components, back to back"
    );

    List<Type>& all = buffer(static_cast<const Type*>(nullptr));
    if (Pstream::master())
    {
        all.setSize(nGlobal_);
        forAll(all, j)
        {
            const std::size_t g = procToGlobal_[j];
            for (direction c = 0; c < nCmpt; ++c)
            {
                setComponent(all[j], c) = src[nCmpt*g + c];
            }
        }
    }
    procCells_.scatter(all, local);
}


// * * * * * * * * * * * * * Explicit Instantiations * * * * * * * * * * * * //

template void Foam::globalCellOrder::gather(const UList<scalar>&, double*) const;
template void Foam::globalCellOrder::gather(const UList<vector>&, double*) const;
template void Foam::globalCellOrder::scatter(const double*, UList<scalar>&) const;
template void Foam::globalCellOrder::scatter(const double*, UList<vector>&) const;


// ************************************************************************* //
