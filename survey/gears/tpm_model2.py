"""TPM model 2 (Bahk & Parker 2013, Section 2.2): relief as an excitation.

Each mesh keeps its time-varying "with TPM" stiffness k(t) = sum_b k_b(t) on the
left-hand side, and the relief enters as a displacement excitation e(t): the
loaded static transmission error of the mesh's decoupled pair with relief minus
that without, both under the mean mesh load W = T / (N r_s), each planet at its
own mesh phase,

    f_mesh = k(t) max(b . x - e(t), 0),   e = STE_relief(t) - W / k(t).

Both STEs are taken on the left-hand side's stiffness k(t): the unrelieved one
solves Eq. (8), W = k(t) STE, so it is W / k(t). This is what makes Eqs. (9)-(10)
hold: the decoupled pair's static deflection under W, k(t) max(delta - e, 0) = W,
is then the relieved STE at every mesh position, and the mean mesh force is W.
Subtracting an STE taken on the unmodified stiffness instead would leave the
extra force W (k / k_unmodified - 1) whenever the "with TPM" stiffness differs
from the unmodified one (up to 19 % of W on system 1).

Model 1 (survey.gears.contact) resolves every tooth pair instead. Without relief
e = 0 and k(t) max(delta, 0) = sum_b k_b max(delta, 0): the models agree.
"""

from __future__ import annotations

from .contact import ContactTables, contact_tables_at
from .matrices import LumpedModel
from .parameters import GearSystem
from .static import pair_load, pair_ste

__all__ = ["relief_excitation_tables_at"]


def relief_excitation_tables_at(
    system: GearSystem, model: LumpedModel, stiffness_model: str, phases, side=0
) -> ContactTables:
    """Model-2 tables in the form of model 1's, one slot per mesh.

    Parameters
    ----------
    system : the gear, with its relief amounts [m]
    model : its lumped model (mesh vectors)
    stiffness_model : as for `contact_tables`
    phases : mesh phases [cycles]
    side : 0 the value there, -1 / +1 the left / right limit (k and e jump where
        model 1's pairs do, survey.gears.contact.contact_tables_at)

    Returns
    -------
    ContactTables with stiffness k(t) = sum_b k_b(t) [N/m] (the "with TPM" stiffness
    of a relieved mesh) and relief e(t) = STE_relief(t) - W / k(t) [m] (Eqs. 8-10),
    so the same kernel integrates either model.
    """
    relieved = contact_tables_at(system, model, stiffness_model, phases, side)
    load = pair_load(system)
    stiffness = relieved.stiffness.sum(axis=2, keepdims=True)
    excitation = pair_ste(relieved, load) - load / stiffness[:, :, 0]
    return ContactTables(
        mesh_vectors=relieved.mesh_vectors,
        stiffness=stiffness,
        relief=excitation[:, :, None],
        phases=relieved.phases,
    )
