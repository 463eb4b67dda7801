//! Contract (issue 18, diagnosis): `agvlab margins` on the steering loop. Independent
//! fact: an LQR loop broken at one input of a diagonal-R design keeps at least 60° of
//! phase margin (Kalman's guarantee) — the design model alone, at every speed. The
//! steering servo's lag takes margin, more the faster the car goes.

use clap::Parser;

fn table(args: &[&str]) -> Vec<Vec<f64>> {
    let cli =
        agvlab::cli::Cli::try_parse_from(["agvlab", "margins"].iter().chain(args.iter()).copied())
            .expect("args");
    let text = agvlab::cli::run(&cli).expect("runs");
    text.lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| V"))
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|c| {
                    c.trim()
                        .replace('∞', "inf")
                        .parse::<f64>()
                        .unwrap_or(f64::NAN)
                })
                .collect()
        })
        .collect()
}

#[test]
fn lqr_keeps_kalmans_sixty_degrees_and_the_servo_takes_margin_with_speed() {
    std::env::set_current_dir(env!("CARGO_MANIFEST_DIR")).expect("root");
    for vehicle in ["car", "ws4"] {
        let rows = table(&[vehicle, "--rho", "inf"]);
        assert_eq!(rows.len(), 6, "{vehicle}");
        for r in &rows {
            assert!(r[1] >= 60.0, "{vehicle} at {} m/s: PM {}", r[0], r[1]);
            assert!(r[5] < r[1], "the servo adds phase lag");
        }
        let with_servo: Vec<f64> = rows.iter().map(|r| r[5]).collect();
        assert!(with_servo.windows(2).all(|w| w[1] < w[0]), "{with_servo:?}");
    }
    // The shipped H∞ car: the delay margin with the servo falls below 50 ms by 20 m/s.
    let hinf = table(&["car"]);
    let at_20 = hinf.iter().find(|r| r[0] == 20.0).expect("20 m/s");
    assert!(at_20[8] < 0.05 && at_20[8] > 0.0, "{at_20:?}");
}
