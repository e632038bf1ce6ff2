use ftfof_moo::problems::*;
use ftfof_moo::*;
use std::time::Instant;

fn main() {
    let seeds = 10u64;
    let t = Instant::now();
    let mut v = vec![];
    for s in 0..seeds {
        let p = Zdt1::new(30);
        let r = minimize(&p, &Nsga2::new(), Termination::NGen(200), s, NoCallback).unwrap();
        let i = igd(&r.f, &p.pareto_front(1000)).unwrap();
        let hv = hypervolume(&r.f, &[1.1, 1.1]).unwrap();
        v.push((i, hv, r.f.rows()));
    }
    println!("zdt1 200: {:?} {:?}", v, t.elapsed() / seeds as u32);
    macro_rules! hvrun {
        ($p:expr, $r:expr, $name:literal) => {{
            let p = $p;
            let mut hvs = vec![];
            let mut nf = vec![];
            for s in 0..seeds {
                let r = minimize(&p, &Nsga2::new(), Termination::NGen(250), s, NoCallback).unwrap();
                hvs.push(hypervolume(&r.f, &$r).unwrap());
                nf.push((r.f.rows(), r.pop.n_feasible(), r.feasible));
            }
            hvs.sort_by(f64::total_cmp);
            println!(
                "{} median {} all {:?} {:?}",
                $name,
                (hvs[4] + hvs[5]) / 2.0,
                hvs,
                nf
            );
        }};
    }
    hvrun!(Zdt1::new(30), [1.1, 1.1], "zdt1");
    hvrun!(Zdt2::new(30), [1.1, 1.1], "zdt2");
    hvrun!(Zdt3::new(30), [0.9370161519, 1.177336901], "zdt3");
    hvrun!(Dtlz2::new(10, 3), [1.1, 1.1, 1.1], "dtlz2");
    hvrun!(Bnh, [149.6, 54.6], "bnh");
    hvrun!(Srn, [231.2115776, -5.958038396], "srn");
    println!("total {:?}", t.elapsed());
}
