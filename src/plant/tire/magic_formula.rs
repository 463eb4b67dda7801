//! Pacejka's Magic Formula, MF 5.2 (PAC2002) at zero camber: pure and combined slip
//! with load dependence, and load-dependent relaxation lengths.
//!
//! The equations and coefficient names are those of Pacejka, *Tire and Vehicle
//! Dynamics* (2nd ed., 2006), §4.3.2, in the ISO-W axis system of `.tir` property
//! files (x forward, y left, z up): `α* = tan α = v_y/|v_x|` is positive when the
//! contact moves to the left of the wheel's heading, the lateral force opposes it
//! (`p_Ky1 < 0`, `p_Dy1 > 0`), and `κ = (ω R − v_x)/|v_x|`. With `F'_z0 = λ_Fz0 F_z0`
//! and `df_z = (F_z − F'_z0)/F'_z0`:
//!
//! ```text
//! pure longitudinal  κ_x = κ + S_Hx,  S_Hx = (p_Hx1 + p_Hx2 df_z) λ_Hx
//!                    C_x = p_Cx1 λ_Cx,  D_x = (p_Dx1 + p_Dx2 df_z) λ_μx F_z
//!                    E_x = (p_Ex1 + p_Ex2 df_z + p_Ex3 df_z²)(1 − p_Ex4 sgn κ_x) λ_Ex  ≤ 1
//!                    K_x = F_z (p_Kx1 + p_Kx2 df_z) exp(p_Kx3 df_z) λ_Kx,  B_x = K_x/(C_x D_x)
//!                    S_Vx = F_z (p_Vx1 + p_Vx2 df_z) λ_Vx λ_μx    (λ_μx with the road's μ, as in D_x)
//!                    F_x0 = D_x sin[C_x atan{B_x κ_x − E_x (B_x κ_x − atan B_x κ_x)}] + S_Vx
//! pure lateral       α_y = α* + S_Hy,  S_Hy = (p_Hy1 + p_Hy2 df_z) λ_Hy
//!                    C_y = p_Cy1 λ_Cy,  D_y = (p_Dy1 + p_Dy2 df_z) λ_μy F_z
//!                    E_y = (p_Ey1 + p_Ey2 df_z)(1 − p_Ey3 sgn α_y) λ_Ey  ≤ 1
//!                    K_y = p_Ky1 F'_z0 sin[p_Ky4 atan{F_z/(p_Ky2 F'_z0)}] λ_Ky,  B_y = K_y/(C_y D_y)
//!                    S_Vy = F_z (p_Vy1 + p_Vy2 df_z) λ_Vy λ_μy    (likewise)
//!                    F_y0 = D_y sin[C_y atan{B_y α_y − E_y (B_y α_y − atan B_y α_y)}] + S_Vy
//! combined           G_xα = cos[C_xα atan{B_xα α_S − E_xα(…)}] / (the same at α_S = S_Hxα)
//!                      B_xα = r_Bx1 cos[atan(r_Bx2 κ)] λ_xα, C_xα = r_Cx1,
//!                      E_xα = r_Ex1 + r_Ex2 df_z ≤ 1, α_S = α* + r_Hx1;  F_x = G_xα F_x0
//!                    G_yκ = cos[C_yκ atan{B_yκ κ_S − E_yκ(…)}] / (the same at κ_S = S_Hyκ)
//!                      B_yκ = r_By1 cos[atan{r_By2 (α* − r_By3)}] λ_yκ, C_yκ = r_Cy1,
//!                      E_yκ = r_Ey1 + r_Ey2 df_z ≤ 1, κ_S = κ + r_Hy1 + r_Hy2 df_z
//!                    S_Vyκ = μ_y F_z (r_Vy1 + r_Vy2 df_z) cos[atan(r_Vy4 α*)] sin[r_Vy5 atan(r_Vy6 κ)] λ_Vyκ
//!                    F_y = G_yκ F_y0 + S_Vyκ
//! relaxation         σ_κ = F_z (p_Tx1 + p_Tx2 df_z) exp(−p_Tx3 df_z) (R_0/F_z0) λ_σκ
//!                    σ_α = p_Ty1 sin[2 atan{F_z/(p_Ty2 F'_z0)}] R_0 λ_Fz0 λ_σα
//! ```
//!
//! `p_Ky4` is MF 6.1's curvature of the stiffness against load (2 in MF 5.2, its
//! default), so MF 6.1 files evaluate exactly at zero camber and nominal inflation
//! pressure. Left out, and said so wherever the model is documented: camber (every
//! `γ` term is zero), turn slip, inflation pressure (the pressure terms of MF 6.1 are
//! those of the nominal pressure), the speed dependence of friction (`λ_μV`), and the
//! aligning, overturning and rolling-resistance moments: the plant applies the tire's
//! force at the contact point and no moment about the vertical, as with the linear
//! tire (the steering is a servo that holds its angle against such moments).
//!
//! The `ε` guards of the book (`B = K/(C D + ε)`) are `1e-9` here.

/// Declares the coefficient set: field, the book's name (vehicle files), the `.tir`
/// name and section, the default (`None`: required), and what it is.
macro_rules! coefficients {
    ($( $field:ident, $book:literal, $tir:literal, $section:literal, $default:expr, $doc:literal; )*) => {
        /// The coefficients of one Magic Formula tire (see the module docs).
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[allow(non_snake_case)]
        pub struct Coefficients {
            $( #[doc = $doc] pub $field: f64, )*
        }

        /// One coefficient: its book name, `.tir` name and section, default, meaning.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub struct CoefficientInfo {
            /// The name in vehicle files (the book's, `p_Cy1`).
            pub book: &'static str,
            /// The name in `.tir` files (`PCY1`).
            pub tir: &'static str,
            /// The `.tir` section it is read from.
            pub section: &'static str,
            /// The value when absent; `None`: it must be given.
            pub default: Option<f64>,
            /// What it is.
            pub doc: &'static str,
        }

        /// Every coefficient, in the order of the module docs.
        pub const COEFFICIENTS: &[CoefficientInfo] = &[
            $( CoefficientInfo { book: $book, tir: $tir, section: $section, default: $default, doc: $doc }, )*
        ];

        impl Coefficients {
            /// A set with every coefficient at its default and the required ones NaN.
            #[must_use]
            pub fn defaults() -> Self {
                Self { $( $field: $default.unwrap_or(f64::NAN), )* }
            }

            /// The coefficient of book name `book`, for setting.
            pub fn by_book_name(&mut self, book: &str) -> Option<&mut f64> {
                match book {
                    $( $book => Some(&mut self.$field), )*
                    _ => None,
                }
            }

            /// The coefficient of `.tir` name `tir` (case-insensitive), for setting.
            pub fn by_tir_name(&mut self, tir: &str) -> Option<&mut f64> {
                $( if tir.eq_ignore_ascii_case($tir) { return Some(&mut self.$field); } )*
                None
            }

            /// The coefficient of book name `book`.
            #[must_use]
            pub fn get(&self, book: &str) -> Option<f64> {
                match book {
                    $( $book => Some(self.$field), )*
                    _ => None,
                }
            }
        }
    };
}

coefficients! {
    f_z0, "F_z0", "FNOMIN", "VERTICAL", None, "Nominal load `F_z0`, N.";
    r_0, "R_0", "UNLOADED_RADIUS", "DIMENSION", None, "Unloaded radius `R_0`, m (relaxation lengths).";
    p_cx1, "p_Cx1", "PCX1", "LONGITUDINAL_COEFFICIENTS", None, "Shape factor `C_x`.";
    p_dx1, "p_Dx1", "PDX1", "LONGITUDINAL_COEFFICIENTS", None, "Longitudinal friction `μ_x` at `F_z0`.";
    p_dx2, "p_Dx2", "PDX2", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Variation of `μ_x` with load.";
    p_ex1, "p_Ex1", "PEX1", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Curvature `E_x` at `F_z0`.";
    p_ex2, "p_Ex2", "PEX2", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Variation of `E_x` with load.";
    p_ex3, "p_Ex3", "PEX3", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Variation of `E_x` with load squared.";
    p_ex4, "p_Ex4", "PEX4", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "`E_x` asymmetry (drive/brake).";
    p_kx1, "p_Kx1", "PKX1", "LONGITUDINAL_COEFFICIENTS", None, "Slip stiffness `K_x/F_z` at `F_z0`.";
    p_kx2, "p_Kx2", "PKX2", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Variation of `K_x/F_z` with load.";
    p_kx3, "p_Kx3", "PKX3", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Exponent of `K_x/F_z` with load.";
    p_hx1, "p_Hx1", "PHX1", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Horizontal shift `S_Hx` at `F_z0`.";
    p_hx2, "p_Hx2", "PHX2", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Variation of `S_Hx` with load.";
    p_vx1, "p_Vx1", "PVX1", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Vertical shift `S_Vx/F_z` at `F_z0`.";
    p_vx2, "p_Vx2", "PVX2", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Variation of `S_Vx/F_z` with load.";
    r_bx1, "r_Bx1", "RBX1", "LONGITUDINAL_COEFFICIENTS", None, "Combined slip: slope factor of `G_xα`.";
    r_bx2, "r_Bx2", "RBX2", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Combined slip: variation of the slope with `κ`.";
    r_cx1, "r_Cx1", "RCX1", "LONGITUDINAL_COEFFICIENTS", None, "Combined slip: shape factor of `G_xα`.";
    r_ex1, "r_Ex1", "REX1", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Combined slip: curvature of `G_xα`.";
    r_ex2, "r_Ex2", "REX2", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Combined slip: its variation with load.";
    r_hx1, "r_Hx1", "RHX1", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Combined slip: shift of `G_xα`.";
    p_tx1, "p_Tx1", "PTX1", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Relaxation length `σ_κ/R_0` at `F_z0` (0: no lag).";
    p_tx2, "p_Tx2", "PTX2", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Variation of `σ_κ` with load.";
    p_tx3, "p_Tx3", "PTX3", "LONGITUDINAL_COEFFICIENTS", Some(0.0), "Exponent of `σ_κ` with load.";
    p_cy1, "p_Cy1", "PCY1", "LATERAL_COEFFICIENTS", None, "Shape factor `C_y`.";
    p_dy1, "p_Dy1", "PDY1", "LATERAL_COEFFICIENTS", None, "Lateral friction `μ_y` at `F_z0`.";
    p_dy2, "p_Dy2", "PDY2", "LATERAL_COEFFICIENTS", Some(0.0), "Variation of `μ_y` with load.";
    p_ey1, "p_Ey1", "PEY1", "LATERAL_COEFFICIENTS", Some(0.0), "Curvature `E_y` at `F_z0`.";
    p_ey2, "p_Ey2", "PEY2", "LATERAL_COEFFICIENTS", Some(0.0), "Variation of `E_y` with load.";
    p_ey3, "p_Ey3", "PEY3", "LATERAL_COEFFICIENTS", Some(0.0), "`E_y` asymmetry.";
    p_ky1, "p_Ky1", "PKY1", "LATERAL_COEFFICIENTS", None, "Peak cornering stiffness `K_y/F_z0` (negative in ISO-W).";
    p_ky2, "p_Ky2", "PKY2", "LATERAL_COEFFICIENTS", None, "Load at the peak of `K_y`, in `F_z0`.";
    p_ky4, "p_Ky4", "PKY4", "LATERAL_COEFFICIENTS", Some(2.0), "Curvature of `K_y` against load (MF 6.1; 2 in MF 5.2).";
    p_hy1, "p_Hy1", "PHY1", "LATERAL_COEFFICIENTS", Some(0.0), "Horizontal shift `S_Hy` at `F_z0`, rad.";
    p_hy2, "p_Hy2", "PHY2", "LATERAL_COEFFICIENTS", Some(0.0), "Variation of `S_Hy` with load.";
    p_vy1, "p_Vy1", "PVY1", "LATERAL_COEFFICIENTS", Some(0.0), "Vertical shift `S_Vy/F_z` at `F_z0`.";
    p_vy2, "p_Vy2", "PVY2", "LATERAL_COEFFICIENTS", Some(0.0), "Variation of `S_Vy/F_z` with load.";
    r_by1, "r_By1", "RBY1", "LATERAL_COEFFICIENTS", None, "Combined slip: slope factor of `G_yκ`.";
    r_by2, "r_By2", "RBY2", "LATERAL_COEFFICIENTS", Some(0.0), "Combined slip: variation of the slope with `α`.";
    r_by3, "r_By3", "RBY3", "LATERAL_COEFFICIENTS", Some(0.0), "Combined slip: shift of that variation, rad.";
    r_cy1, "r_Cy1", "RCY1", "LATERAL_COEFFICIENTS", None, "Combined slip: shape factor of `G_yκ`.";
    r_ey1, "r_Ey1", "REY1", "LATERAL_COEFFICIENTS", Some(0.0), "Combined slip: curvature of `G_yκ`.";
    r_ey2, "r_Ey2", "REY2", "LATERAL_COEFFICIENTS", Some(0.0), "Combined slip: its variation with load.";
    r_hy1, "r_Hy1", "RHY1", "LATERAL_COEFFICIENTS", Some(0.0), "Combined slip: shift of `G_yκ`.";
    r_hy2, "r_Hy2", "RHY2", "LATERAL_COEFFICIENTS", Some(0.0), "Combined slip: its variation with load.";
    r_vy1, "r_Vy1", "RVY1", "LATERAL_COEFFICIENTS", Some(0.0), "`κ`-induced side force `S_Vyκ/(μ_y F_z)` at `F_z0`.";
    r_vy2, "r_Vy2", "RVY2", "LATERAL_COEFFICIENTS", Some(0.0), "Its variation with load.";
    r_vy4, "r_Vy4", "RVY4", "LATERAL_COEFFICIENTS", Some(0.0), "Its variation with `α`.";
    r_vy5, "r_Vy5", "RVY5", "LATERAL_COEFFICIENTS", Some(0.0), "Its variation with `κ`.";
    r_vy6, "r_Vy6", "RVY6", "LATERAL_COEFFICIENTS", Some(0.0), "Its variation with `atan κ`.";
    p_ty1, "p_Ty1", "PTY1", "LATERAL_COEFFICIENTS", Some(0.0), "Peak relaxation length `σ_α/R_0` (0: no lag).";
    p_ty2, "p_Ty2", "PTY2", "LATERAL_COEFFICIENTS", Some(1.0), "Load at that peak, in `F_z0`.";
    c_x, "c_x", "LONGITUDINAL_STIFFNESS", "STRUCTURAL", Some(0.0), "MF 6.x carcass longitudinal stiffness, N/m: `σ_κ = K_x/c_x` when `p_Tx1` is 0.";
    c_y, "c_y", "LATERAL_STIFFNESS", "STRUCTURAL", Some(0.0), "MF 6.x carcass lateral stiffness, N/m: `σ_α = |K_y|/c_y` when `p_Ty1` is 0.";
    lambda_fz0, "lambda_Fz0", "LFZO", "SCALING_COEFFICIENTS", Some(1.0), "Scale of the nominal load.";
    lambda_cx, "lambda_Cx", "LCX", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `C_x`.";
    lambda_mux, "lambda_mux", "LMUX", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `μ_x` (the road's μ multiplies it).";
    lambda_ex, "lambda_Ex", "LEX", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `E_x`.";
    lambda_kx, "lambda_Kx", "LKX", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `K_x`.";
    lambda_hx, "lambda_Hx", "LHX", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `S_Hx`.";
    lambda_vx, "lambda_Vx", "LVX", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `S_Vx`.";
    lambda_cy, "lambda_Cy", "LCY", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `C_y`.";
    lambda_muy, "lambda_muy", "LMUY", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `μ_y` (the road's μ multiplies it).";
    lambda_ey, "lambda_Ey", "LEY", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `E_y`.";
    lambda_ky, "lambda_Ky", "LKY", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `K_y`.";
    lambda_hy, "lambda_Hy", "LHY", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `S_Hy`.";
    lambda_vy, "lambda_Vy", "LVY", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `S_Vy`.";
    lambda_xalpha, "lambda_xalpha", "LXAL", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `B_xα`.";
    lambda_ykappa, "lambda_ykappa", "LYKA", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `B_yκ`.";
    lambda_vykappa, "lambda_Vykappa", "LVYKA", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `S_Vyκ`.";
    lambda_sigma_kappa, "lambda_sigma_kappa", "LSGKP", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `σ_κ`.";
    lambda_sigma_alpha, "lambda_sigma_alpha", "LSGAL", "SCALING_COEFFICIENTS", Some(1.0), "Scale of `σ_α`.";
}

/// The book's `ε`.
const EPS: f64 = 1e-9;

/// `sin[C atan{B x − E (B x − atan B x)}]`-type kernel: `C atan{…}`.
fn kernel(b: f64, c: f64, e: f64, x: f64) -> f64 {
    let bx = b * x;
    c * (bx - e * (bx - bx.atan())).atan()
}

/// What the road and the events do to a tire: a factor on its slip stiffnesses and the
/// road's friction coefficient (the factor on `λ_μx`, `λ_μy`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Road {
    /// Factor on `K_x` and `K_y`.
    pub stiffness_scale: f64,
    /// The road's μ.
    pub friction: f64,
}

impl Road {
    /// The nominal road (μ = 1, stiffness as the file).
    pub const NOMINAL: Self = Self {
        stiffness_scale: 1.0,
        friction: 1.0,
    };
}

/// The per-load quantities of one evaluation.
#[derive(Debug, Clone, Copy)]
struct AtLoad {
    fz: f64,
    dfz: f64,
    mux: f64,
    muy: f64,
}

impl Coefficients {
    fn at_load(&self, fz: f64, road: &Road) -> AtLoad {
        let fz0 = self.lambda_fz0 * self.f_z0;
        let dfz = (fz - fz0) / fz0;
        AtLoad {
            fz,
            dfz,
            mux: (self.p_dx1 + self.p_dx2 * dfz) * self.lambda_mux * road.friction,
            muy: (self.p_dy1 + self.p_dy2 * dfz) * self.lambda_muy * road.friction,
        }
    }

    /// Longitudinal slip stiffness `K_x = ∂F_x0/∂κ` at the origin, N.
    #[must_use]
    pub fn longitudinal_stiffness(&self, fz: f64, road: &Road) -> f64 {
        let dfz = self.at_load(fz, road).dfz;
        fz * (self.p_kx1 + self.p_kx2 * dfz)
            * (self.p_kx3 * dfz).exp()
            * self.lambda_kx
            * road.stiffness_scale
    }

    /// Cornering stiffness `K_y = ∂F_y0/∂α*` at the origin, N/rad (negative in ISO-W).
    #[must_use]
    pub fn cornering_stiffness(&self, fz: f64, road: &Road) -> f64 {
        let fz0 = self.lambda_fz0 * self.f_z0;
        self.p_ky1
            * fz0
            * (self.p_ky4 * (fz / (self.p_ky2 * fz0)).atan()).sin()
            * self.lambda_ky
            * road.stiffness_scale
    }

    /// Pure longitudinal force `F_x0(κ)`, N.
    fn fx0(&self, l: &AtLoad, road: &Road, kappa: f64) -> f64 {
        let sh = (self.p_hx1 + self.p_hx2 * l.dfz) * self.lambda_hx;
        let kx = kappa + sh;
        let c = self.p_cx1 * self.lambda_cx;
        let d = l.mux * l.fz;
        let e = ((self.p_ex1 + self.p_ex2 * l.dfz + self.p_ex3 * l.dfz * l.dfz)
            * (1.0 - self.p_ex4 * kx.signum())
            * self.lambda_ex)
            .min(1.0);
        let k = self.longitudinal_stiffness(l.fz, road);
        let b = k / (c * d + EPS);
        let sv = l.fz
            * (self.p_vx1 + self.p_vx2 * l.dfz)
            * self.lambda_vx
            * self.lambda_mux
            * road.friction;
        d * kernel(b, c, e, kx).sin() + sv
    }

    /// Pure lateral force `F_y0(α*)`, N.
    fn fy0(&self, l: &AtLoad, road: &Road, alpha_star: f64) -> f64 {
        let sh = (self.p_hy1 + self.p_hy2 * l.dfz) * self.lambda_hy;
        let ay = alpha_star + sh;
        let c = self.p_cy1 * self.lambda_cy;
        let d = l.muy * l.fz;
        let e =
            ((self.p_ey1 + self.p_ey2 * l.dfz) * (1.0 - self.p_ey3 * ay.signum()) * self.lambda_ey)
                .min(1.0);
        let k = self.cornering_stiffness(l.fz, road);
        let b = k / (c * d + EPS.copysign(c * d));
        let sv = l.fz
            * (self.p_vy1 + self.p_vy2 * l.dfz)
            * self.lambda_vy
            * self.lambda_muy
            * road.friction;
        d * kernel(b, c, e, ay).sin() + sv
    }

    /// `G_xα`: the share of `F_x0` left at slip angle `α*`.
    fn g_x_alpha(&self, l: &AtLoad, alpha_star: f64, kappa: f64) -> f64 {
        let b = self.r_bx1 * (self.r_bx2 * kappa).atan().cos() * self.lambda_xalpha;
        let c = self.r_cx1;
        let e = (self.r_ex1 + self.r_ex2 * l.dfz).min(1.0);
        let sh = self.r_hx1;
        kernel(b, c, e, alpha_star + sh).cos() / kernel(b, c, e, sh).cos()
    }

    /// `G_yκ` and `S_Vyκ`: the share of `F_y0` left at slip `κ`, and the side force
    /// the slip induces, N.
    fn g_y_kappa(&self, l: &AtLoad, alpha_star: f64, kappa: f64) -> (f64, f64) {
        let b =
            self.r_by1 * (self.r_by2 * (alpha_star - self.r_by3)).atan().cos() * self.lambda_ykappa;
        let c = self.r_cy1;
        let e = (self.r_ey1 + self.r_ey2 * l.dfz).min(1.0);
        let sh = self.r_hy1 + self.r_hy2 * l.dfz;
        let g = kernel(b, c, e, kappa + sh).cos() / kernel(b, c, e, sh).cos();
        let dv = l.muy
            * l.fz
            * (self.r_vy1 + self.r_vy2 * l.dfz)
            * (self.r_vy4 * alpha_star).atan().cos();
        let sv = dv * (self.r_vy5 * (self.r_vy6 * kappa).atan()).sin() * self.lambda_vykappa;
        (g, sv)
    }

    /// Combined-slip forces `(F_x, F_y)` at load `fz`, slip `α* = tan α` and `κ`, N.
    #[must_use]
    pub fn forces(&self, fz: f64, road: &Road, alpha_star: f64, kappa: f64) -> (f64, f64) {
        if fz <= 0.0 {
            return (0.0, 0.0);
        }
        let l = self.at_load(fz, road);
        let fx = self.g_x_alpha(&l, alpha_star, kappa) * self.fx0(&l, road, kappa);
        let (g, sv) = self.g_y_kappa(&l, alpha_star, kappa);
        (fx, g * self.fy0(&l, road, alpha_star) + sv)
    }

    /// Pure-slip forces `F_x0(κ)`, `F_y0(α*)`, N.
    #[must_use]
    pub fn pure_forces(&self, fz: f64, road: &Road, alpha_star: f64, kappa: f64) -> (f64, f64) {
        if fz <= 0.0 {
            return (0.0, 0.0);
        }
        let l = self.at_load(fz, road);
        (self.fx0(&l, road, kappa), self.fy0(&l, road, alpha_star))
    }

    /// The longitudinal force at combined slip, N.
    fn fx(&self, l: &AtLoad, road: &Road, alpha_star: f64, kappa: f64) -> f64 {
        self.g_x_alpha(l, alpha_star, kappa) * self.fx0(l, road, kappa)
    }

    /// The friction coefficients `(μ_x, μ_y)` at load `fz` on `road`.
    #[must_use]
    pub fn friction(&self, fz: f64, road: &Road) -> (f64, f64) {
        let l = self.at_load(fz, road);
        (l.mux, l.muy)
    }

    /// Relaxation lengths `(σ_κ, σ_α)` at load `fz`, m: MF 5.2's from `p_Tx*`, `p_Ty*`,
    /// or, where those are zero, MF 6.x's from the carcass stiffnesses (`σ = K/c`).
    #[must_use]
    pub fn relaxation_lengths(&self, fz: f64) -> (f64, f64) {
        if fz <= 0.0 {
            return (0.0, 0.0);
        }
        let road = Road::NOMINAL;
        let carcass = |k: f64, c: f64| if c > 0.0 { k.abs() / c } else { 0.0 };
        let fz0 = self.lambda_fz0 * self.f_z0;
        let dfz = (fz - fz0) / fz0;
        let sk = fz * (self.p_tx1 + self.p_tx2 * dfz) * (-self.p_tx3 * dfz).exp() * self.r_0
            / self.f_z0
            * self.lambda_sigma_kappa;
        let sa = self.p_ty1
            * (2.0 * (fz / (self.p_ty2 * fz0)).atan()).sin()
            * self.r_0
            * self.lambda_fz0
            * self.lambda_sigma_alpha;
        let sk = if self.p_tx1 == 0.0 {
            carcass(self.longitudinal_stiffness(fz, &road), self.c_x) * self.lambda_sigma_kappa
        } else {
            sk
        };
        let sa = if self.p_ty1 == 0.0 {
            carcass(self.cornering_stiffness(fz, &road), self.c_y) * self.lambda_sigma_alpha
        } else {
            sa
        };
        (sk.max(0.0), sa.max(0.0))
    }

    /// The peak of the pure lateral force and its slip angle at load `fz`: `(|F_y|max,
    /// α_peak)` (N, rad), by a scan of `α` in `[0, 30°]` at 0.01° refined by golden
    /// section.
    #[must_use]
    pub fn lateral_peak(&self, fz: f64, road: &Road) -> (f64, f64) {
        let f = |a: f64| self.pure_forces(fz, road, a.tan(), 0.0).1.abs();
        peak_of(f, 30f64.to_radians())
    }

    /// The peak of the pure longitudinal force (drive side) and its slip.
    #[must_use]
    pub fn longitudinal_peak(&self, fz: f64, road: &Road) -> (f64, f64) {
        let f = |k: f64| self.pure_forces(fz, road, 0.0, k).0;
        peak_of(f, 1.0)
    }

    /// Solves the longitudinal force implicitly: `F = F_x(α*, κ)` with the slip itself
    /// an affine function of the force, `κ = k0 − k1 F` (the wheel's spin gives way by
    /// `k1 F` over the step; see [`super::ContactState`]). Returns `(F_x, κ)`.
    ///
    /// `F − F_x(κ(F))` is negative at `F = −M` and positive at `F = M` for `M` above
    /// `|F_x|`'s bound, so a root is bracketed; Newton's steps (derivative by a central
    /// difference in `κ`) are kept inside the bracket and replaced by bisection when
    /// they leave it, to `1e-9 M`.
    #[must_use]
    pub fn solve_longitudinal(
        &self,
        fz: f64,
        road: &Road,
        alpha_star: f64,
        k0: f64,
        k1: f64,
    ) -> (f64, f64) {
        if fz <= 0.0 {
            return (0.0, k0);
        }
        let l = self.at_load(fz, road);
        if k1 <= 0.0 {
            return (self.fx(&l, road, alpha_star, k0), k0);
        }
        let g0 = {
            let b = self.r_bx1 * self.lambda_xalpha;
            kernel(
                b,
                self.r_cx1,
                (self.r_ex1 + self.r_ex2 * l.dfz).min(1.0),
                self.r_hx1,
            )
            .cos()
            .abs()
        };
        let sv = l.fz
            * (self.p_vx1 + self.p_vx2 * l.dfz)
            * self.lambda_vx
            * self.lambda_mux
            * road.friction;
        let bound = ((l.mux * l.fz).abs() + sv.abs()) / g0.max(1e-3) + 1.0;
        let h = |f: f64| f - self.fx(&l, road, alpha_star, k0 - k1 * f);
        let (mut lo, mut hi) = (-bound, bound);
        // Start from the linearized solution, inside the bracket.
        let kx = self.longitudinal_stiffness(fz, road);
        let mut f = (kx * k0 / (1.0 + kx * k1)).clamp(lo, hi);
        let tol = 1e-9 * bound;
        for _ in 0..60 {
            let hf = h(f);
            if hf == 0.0 {
                break;
            }
            if hf < 0.0 {
                lo = f;
            } else {
                hi = f;
            }
            let step = 1e-7_f64.max(1e-7 * k0.abs());
            let kap = k0 - k1 * f;
            let dfx = (self.fx(&l, road, alpha_star, kap + step)
                - self.fx(&l, road, alpha_star, kap - step))
                / (2.0 * step);
            let dh = 1.0 + k1 * dfx;
            let newton = f - hf / dh;
            let next = if dh > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            let done = (next - f).abs() <= tol || hi - lo <= tol;
            f = next;
            if done {
                break;
            }
        }
        (f, k0 - k1 * f)
    }
}

/// The maximum of a unimodal-near-the-peak `f` on `[0, x_max]`: a scan in 3000 steps,
/// then golden-section refinement around the best sample. Returns `(f_max, x_at)`.
fn peak_of(f: impl Fn(f64) -> f64, x_max: f64) -> (f64, f64) {
    let n = 3000;
    let h = x_max / f64::from(n);
    let mut best = (f(0.0), 0.0);
    for i in 1..=n {
        let x = h * f64::from(i);
        let v = f(x);
        if v > best.0 {
            best = (v, x);
        }
    }
    let (mut a, mut b) = ((best.1 - h).max(0.0), (best.1 + h).min(x_max));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if f(c) > f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let x = 0.5 * (a + b);
    (f(x).max(best.0), x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A simple set: no shifts, no load dependence, symmetric.
    fn simple() -> Coefficients {
        let mut c = Coefficients::defaults();
        c.f_z0 = 4000.0;
        c.r_0 = 0.3;
        c.p_cx1 = 1.6;
        c.p_dx1 = 1.1;
        c.p_kx1 = 20.0;
        c.p_cy1 = 1.3;
        c.p_dy1 = 1.0;
        c.p_ky1 = -15.0;
        c.p_ky2 = 1.5;
        c.r_bx1 = 12.0;
        c.r_cx1 = 1.0;
        c.r_by1 = 10.0;
        c.r_cy1 = 1.0;
        c
    }

    #[test]
    fn hand_computed_values() {
        // Independent evaluation of the formulas (Python, math module):
        //   fz=4000: Ky = -15*4000*sin(2*atan(1/1.5)) = -55384.615384615...
        //   B_y = Ky/(1.3*4000); Fy0(0.05) = 4000 sin(1.3 atan(B_y 0.05))
        let c = simple();
        let road = Road::NOMINAL;
        let ky = c.cornering_stiffness(4000.0, &road);
        assert!((ky + 55_384.615_384_615_4).abs() < 1e-6, "{ky}");
        let by = ky / (1.3 * 4000.0);
        let expect = 4000.0 * (1.3 * (by * 0.05).atan()).sin();
        let (_, fy) = c.pure_forces(4000.0, &road, 0.05, 0.0);
        assert!((fy - expect).abs() < 1e-6, "{fy} {expect}");
        // The number itself (Python): -2376.3981528...
        assert!((fy + 2_376.398_152_8).abs() < 1e-6, "{fy}");
        // Longitudinal: K_x = 20 F_z, B_x = 20/(1.6·1.1); F_x0(0.02) = 4400 sin(1.6 atan(B 0.02)).
        let (fx, _) = c.pure_forces(4000.0, &road, 0.0, 0.02);
        let bx: f64 = 20.0 * 4000.0 / (1.6 * 4400.0);
        assert!((fx - 4400.0 * (1.6 * (bx * 0.02).atan()).sin()).abs() < 1e-6);
        assert!((fx - 1_539.964_793_1).abs() < 1e-6, "{fx}");
    }

    #[test]
    fn slopes_at_the_origin_are_the_stiffnesses() {
        let c = simple();
        let road = Road::NOMINAL;
        for fz in [2000.0, 4000.0, 6000.0] {
            let h = 1e-6;
            let (_, fy) = c.pure_forces(fz, &road, h, 0.0);
            let (_, fm) = c.pure_forces(fz, &road, -h, 0.0);
            let ky = c.cornering_stiffness(fz, &road);
            assert!(((fy - fm) / (2.0 * h) - ky).abs() < 1e-3 * ky.abs());
            let (fx, _) = c.pure_forces(fz, &road, 0.0, h);
            let (fxm, _) = c.pure_forces(fz, &road, 0.0, -h);
            let kx = c.longitudinal_stiffness(fz, &road);
            assert!(((fx - fxm) / (2.0 * h) - kx).abs() < 1e-3 * kx);
        }
    }

    #[test]
    fn peak_is_d_and_the_road_scales_it() {
        let c = simple();
        let (peak, at) = c.lateral_peak(4000.0, &Road::NOMINAL);
        assert!((peak - 4000.0).abs() < 1e-6, "{peak}");
        assert!(at > 0.05 && at < 0.3, "{at}");
        let wet = Road {
            stiffness_scale: 1.0,
            friction: 0.5,
        };
        let (peak, _) = c.lateral_peak(4000.0, &wet);
        assert!((peak - 2000.0).abs() < 1e-6);
        // The cornering stiffness does not depend on the road's μ.
        assert_eq!(
            c.cornering_stiffness(4000.0, &wet),
            c.cornering_stiffness(4000.0, &Road::NOMINAL)
        );
    }

    /// PAC2002 scales the vertical shifts with `λ_μx`, `λ_μy` — the road's μ included,
    /// as in the peaks. By hand at μ = 0.5, `F_z` = 5000 N (`df_z` = 0.25),
    /// `p_Vx1` = 0.02, `p_Vx2` = 0.01, `p_Vy1` = −0.03, `p_Vy2` = 0.02, `λ_Vx` = `λ_Vy` = 1:
    /// `S_Vx` = 5000 (0.02 + 0.0025) 0.5 = 56.25 N and `S_Vy` = 5000 (−0.03 + 0.005)
    /// 0.5 = −62.5 N, the forces at zero slip (no horizontal shifts); at μ = 1 twice
    /// that.
    #[test]
    fn the_vertical_shifts_scale_with_the_road_s_friction() {
        let mut c = simple();
        c.p_vx1 = 0.02;
        c.p_vx2 = 0.01;
        c.p_vy1 = -0.03;
        c.p_vy2 = 0.02;
        let wet = Road {
            stiffness_scale: 1.0,
            friction: 0.5,
        };
        let (fx, fy) = c.pure_forces(5000.0, &wet, 0.0, 0.0);
        assert!((fx - 56.25).abs() < 1e-9, "{fx}");
        assert!((fy + 62.5).abs() < 1e-9, "{fy}");
        let (fx, fy) = c.pure_forces(5000.0, &Road::NOMINAL, 0.0, 0.0);
        assert!((fx - 112.5).abs() < 1e-9 && (fy + 125.0).abs() < 1e-9);
    }

    #[test]
    fn combined_slip_reduces_each_force() {
        let c = simple();
        let road = Road::NOMINAL;
        let (_, fy_pure) = c.forces(4000.0, &road, 0.05, 0.0);
        let (_, fy_brake) = c.forces(4000.0, &road, 0.05, -0.1);
        assert!(fy_brake.abs() < 0.8 * fy_pure.abs(), "{fy_brake} {fy_pure}");
        let (fx_pure, _) = c.forces(4000.0, &road, 0.0, 0.05);
        let (fx_turn, _) = c.forces(4000.0, &road, 0.1, 0.05);
        assert!(fx_turn < fx_pure && fx_turn > 0.0);
        // G_yκ by hand: B = 10, C = 1, E = 0, no shift: cos(atan(10·0.1)) = cos(π/4).
        let g = c.g_y_kappa(&c.at_load(4000.0, &road), 0.05, -0.1).0;
        assert!((g - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
    }

    #[test]
    fn implicit_solution_is_a_fixed_point() {
        let c = simple();
        let road = Road::NOMINAL;
        for (k0, k1) in [
            (0.02, 1e-5),
            (0.3, 1e-4),
            (-0.5, 2e-4),
            (1.0, 1e-3),
            (0.0, 1e-4),
        ] {
            let (f, kappa) = c.solve_longitudinal(4000.0, &road, 0.03, k0, k1);
            let (fx, _) = c.forces(4000.0, &road, 0.03, kappa);
            assert!((f - fx).abs() < 1e-4, "{k0} {k1}: {f} vs {fx}");
            assert!((kappa - (k0 - k1 * f)).abs() < 1e-15);
        }
    }

    #[test]
    fn relaxation_lengths_follow_the_load() {
        let mut c = simple();
        c.p_ty1 = 2.0;
        c.p_ty2 = 2.0;
        c.p_tx1 = 1.5;
        let (sk, sa) = c.relaxation_lengths(4000.0);
        assert!((sa - 2.0 * (2.0 * 0.5_f64.atan()).sin() * 0.3).abs() < 1e-12);
        assert!((sk - 1.5 * 0.3).abs() < 1e-12);
        assert!(c.relaxation_lengths(2000.0).1 < sa);
    }
}
