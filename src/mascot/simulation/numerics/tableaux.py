"""The explicit Runge-Kutta methods of the solver, each with its error estimate and dense output.

``RK45``: Dormand and Prince's 5(4) pair (Dormand & Prince, J. Comput. Appl. Math. 6, 1980), its
4th-order interpolant ``RK45_P`` as SciPy's ``RK45`` (Shampine, Math. Comp. 46, 1986). ``DOP853``:
Dormand and Prince's 8(5,3) method with its 7th-order dense output, from Hairer, Norsett and
Wanner, Solving Ordinary Differential Equations I (2nd ed., Springer 1993) and their code
dop853.f, the same numbers as ``scipy.integrate.DOP853`` uses (a test checks them against
SciPy's): ``DOP853_A, _B, _C``: the 12 stages; ``_E3, _E5``: the two error estimators (13 entries:
the last is the FSAL stage); ``_A_EXTRA, _C_EXTRA``: three more stages for the dense output; ``_D``:
its interpolation coefficients (16 stages).

``tableau(method, step_control)`` gives the ``Tableau`` the compiled loops read.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# Error estimators and dense outputs the compiled loops know.
ERROR_RK45, ERROR_DOP853 = 0, 1
DENSE_HERMITE, DENSE_DOP853 = 0, 1
METHODS = ("RK45", "DOP853")
STEP_CONTROLS = ("I", "PI")
# Hairer's default for the stabilised step-size control (DOPRI5's WORK(5)).
PI_BETA = 0.04


class Tableau(NamedTuple):
    """An explicit Runge-Kutta method with its error estimate, dense output and step control.

    ``a, b, c``: the stages; ``e`` (RK45) or ``e3, e5`` (DOP853): error weights over the stages
    and the FSAL stage; ``error_order``: the exponent of the step-size control; ``error_kind``
    and ``dense_kind``: which estimator and which interpolant (``ERROR_*``, ``DENSE_*``);
    ``a_extra, c_extra, d``: the extra stages and coefficients of DOP853's interpolant (empty
    otherwise); ``beta``: the PI coefficient of the step-size control (0: SciPy's control).
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    e: np.ndarray
    e3: np.ndarray
    e5: np.ndarray
    error_order: int
    error_kind: int
    dense_kind: int
    a_extra: np.ndarray
    c_extra: np.ndarray
    d: np.ndarray
    beta: float


RK45_A = np.array(
    [
        [0, 0, 0, 0, 0, 0],
        [1 / 5, 0, 0, 0, 0, 0],
        [3 / 40, 9 / 40, 0, 0, 0, 0],
        [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
    ]
)
RK45_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
RK45_C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1])
RK45_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
# SciPy's RK45 dense output: y(t + x h) = y + h sum_j (K^T P)_j x^(j+1), K the 7 stages.
RK45_P = np.array(
    [
        [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0, 0, 0, 0],
        [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
        [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
        [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]
)


def tableau(method: str, step_control: str = "I") -> Tableau:
    """The ``Tableau`` of ``RK45`` (Dormand-Prince 5(4)) or ``DOP853`` (8(5,3)), float64, with the
    step-size control ``"I"`` (SciPy's) or ``"PI"`` (Hairer's stabilised one)."""
    if step_control not in STEP_CONTROLS:
        raise ValueError(f"step_control: unknown step-size control {step_control!r}; choose 'I' or 'PI'")
    beta = PI_BETA if step_control == "PI" else 0.0
    if method == "RK45":
        none = np.zeros((0, 0))
        return Tableau(RK45_A, RK45_B, RK45_C, RK45_E, np.zeros(7), np.zeros(7), 4, ERROR_RK45, DENSE_HERMITE,
                       none, np.zeros(0), none, beta)  # fmt: skip
    if method == "DOP853":
        s = DOP853_N_STAGES
        return Tableau(
            np.ascontiguousarray(DOP853_A, dtype=np.float64),
            np.asarray(DOP853_B, dtype=np.float64),
            np.asarray(DOP853_C, dtype=np.float64),
            np.zeros(s + 1),
            np.asarray(DOP853_E3, dtype=np.float64),
            np.asarray(DOP853_E5, dtype=np.float64),
            7,
            ERROR_DOP853,
            DENSE_DOP853,
            np.ascontiguousarray(DOP853_A_EXTRA, dtype=np.float64),
            np.asarray(DOP853_C_EXTRA, dtype=np.float64),
            np.ascontiguousarray(DOP853_D, dtype=np.float64),
            beta,
        )
    raise ValueError(f"method: unknown integrator {method!r}; choose 'RK45' or 'DOP853'")


DOP853_N_STAGES = 12
DOP853_N_STAGES_EXTENDED = 16
DOP853_INTERPOLATOR_POWER = 7

DOP853_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.05260015195876773, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0197250569845379, 0.0591751709536137, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.02958758547680685, 0.0, 0.08876275643042054, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.2413651341592667, 0.0, -0.8845494793282861, 0.924834003261792, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.037037037037037035, 0.0, 0.0, 0.17082860872947386, 0.12546768756682242, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.037109375, 0.0, 0.0, 0.17025221101954405, 0.06021653898045596, -0.017578125, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [
            0.03709200011850479,
            0.0,
            0.0,
            0.17038392571223998,
            0.10726203044637328,
            -0.015319437748624402,
            0.008273789163814023,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.6241109587160757,
            0.0,
            0.0,
            -3.3608926294469414,
            -0.868219346841726,
            27.59209969944671,
            20.154067550477894,
            -43.48988418106996,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.47766253643826434,
            0.0,
            0.0,
            -2.4881146199716677,
            -0.590290826836843,
            21.230051448181193,
            15.279233632882423,
            -33.28821096898486,
            -0.020331201708508627,
            0.0,
            0.0,
            0.0,
        ],
        [
            -0.9371424300859873,
            0.0,
            0.0,
            5.186372428844064,
            1.0914373489967295,
            -8.149787010746927,
            -18.52006565999696,
            22.739487099350505,
            2.4936055526796523,
            -3.0467644718982196,
            0.0,
            0.0,
        ],
        [
            2.273310147516538,
            0.0,
            0.0,
            -10.53449546673725,
            -2.0008720582248625,
            -17.9589318631188,
            27.94888452941996,
            -2.8589982771350235,
            -8.87285693353063,
            12.360567175794303,
            0.6433927460157636,
            0.0,
        ],
    ]
)

DOP853_B = np.array(
    [
        0.054293734116568765,
        0.0,
        0.0,
        0.0,
        0.0,
        4.450312892752409,
        1.8915178993145003,
        -5.801203960010585,
        0.3111643669578199,
        -0.1521609496625161,
        0.20136540080403034,
        0.04471061572777259,
    ]
)

DOP853_C = np.array(
    [
        0.0,
        0.05260015195876773,
        0.0789002279381516,
        0.1183503419072274,
        0.2816496580927726,
        0.3333333333333333,
        0.25,
        0.3076923076923077,
        0.6512820512820513,
        0.6,
        0.8571428571428571,
        1.0,
    ]
)

DOP853_E3 = np.array(
    [
        -0.18980075407240762,
        0.0,
        0.0,
        0.0,
        0.0,
        4.450312892752409,
        1.8915178993145003,
        -5.801203960010585,
        -0.4226823213237919,
        -0.1521609496625161,
        0.20136540080403034,
        0.02265179219836082,
        0.0,
    ]
)

DOP853_E5 = np.array(
    [
        0.01312004499419488,
        0.0,
        0.0,
        0.0,
        0.0,
        -1.2251564463762044,
        -0.4957589496572502,
        1.6643771824549864,
        -0.35032884874997366,
        0.3341791187130175,
        0.08192320648511571,
        -0.022355307863886294,
        0.0,
    ]
)

DOP853_A_EXTRA = np.array(
    [
        [
            0.056167502283047954,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.25350021021662483,
            -0.2462390374708025,
            -0.12419142326381637,
            0.15329179827876568,
            0.00820105229563469,
            0.007567897660545699,
            -0.008298,
            0.0,
            0.0,
            0.0,
        ],
        [
            0.03183464816350214,
            0.0,
            0.0,
            0.0,
            0.0,
            0.028300909672366776,
            0.053541988307438566,
            -0.05492374857139099,
            0.0,
            0.0,
            -0.00010834732869724932,
            0.0003825710908356584,
            -0.00034046500868740456,
            0.1413124436746325,
            0.0,
            0.0,
        ],
        [
            -0.42889630158379194,
            0.0,
            0.0,
            0.0,
            0.0,
            -4.697621415361164,
            7.683421196062599,
            4.06898981839711,
            0.3567271874552811,
            0.0,
            0.0,
            0.0,
            -0.0013990241651590145,
            2.9475147891527724,
            -9.15095847217987,
            0.0,
        ],
    ]
)

DOP853_C_EXTRA = np.array(
    [
        0.1,
        0.2,
        0.7777777777777778,
    ]
)

DOP853_D = np.array(
    [
        [
            -8.428938276109013,
            0.0,
            0.0,
            0.0,
            0.0,
            0.5667149535193777,
            -3.0689499459498917,
            2.38466765651207,
            2.117034582445028,
            -0.871391583777973,
            2.2404374302607883,
            0.6315787787694688,
            -0.08899033645133331,
            18.148505520854727,
            -9.194632392478356,
            -4.436036387594894,
        ],
        [
            10.427508642579134,
            0.0,
            0.0,
            0.0,
            0.0,
            242.28349177525817,
            165.20045171727028,
            -374.5467547226902,
            -22.113666853125306,
            7.733432668472264,
            -30.674084731089398,
            -9.332130526430229,
            15.697238121770845,
            -31.139403219565178,
            -9.35292435884448,
            35.81684148639408,
        ],
        [
            19.985053242002433,
            0.0,
            0.0,
            0.0,
            0.0,
            -387.0373087493518,
            -189.17813819516758,
            527.8081592054236,
            -11.57390253995963,
            6.8812326946963,
            -1.0006050966910838,
            0.7777137798053443,
            -2.778205752353508,
            -60.19669523126412,
            84.32040550667716,
            11.99229113618279,
        ],
        [
            -25.69393346270375,
            0.0,
            0.0,
            0.0,
            0.0,
            -154.18974869023643,
            -231.5293791760455,
            357.6391179106141,
            93.40532418362432,
            -37.45832313645163,
            104.0996495089623,
            29.8402934266605,
            -43.53345659001114,
            96.32455395918828,
            -39.17726167561544,
            -149.72683625798564,
        ],
    ]
)
