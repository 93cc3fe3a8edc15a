//! Demo selection: every candidate demo of the task (and step, when known) is registered
//! to the test scene with TPS-RPM and the appearance prior, and ranked by the configured
//! combination of bending cost and appearance mismatch (paper section VI).

use std::ops::Range;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use lfd_demos::{Demo, Library, read_demo};
use lfd_registration::{
    Candidate, ClassProbabilities, Cloud, RankEntry, RankParams, Registration, RegistrationError, RpmParams,
    exact_count, rank_clouds_observed, register,
};
use lfd_robot::scene::rope::RopeStep;
use rayon::prelude::*;

use super::config::{TransferConfig, WarpConfig};
use super::perceive::Labelled;

/// One ranked demo.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Ranked {
    /// The demo's id.
    pub id: String,
    /// Its step.
    pub step: String,
    /// The configured score, lowest best.
    pub score: f64,
    /// `bending(f) + bending(g)`.
    pub bending: f64,
    /// Appearance mismatch (with the prior on).
    pub appearance: Option<f64>,
    /// Chi-squared distance of the label histograms (with the prior on).
    pub histogram: Option<f64>,
    /// Whether the costs are from the exact registration (else from screening).
    pub exact: bool,
}

/// What selection reports as it goes.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress {
    /// A stage of the transfer begins or ends.
    Stage(String),
    /// Ranking begins: `screened` demos are screened, then `exact` registered exactly
    /// (the best of each step's screening, or all of a step's demos when they are few).
    Ranking {
        /// How many demos are screened.
        screened: usize,
        /// How many are registered exactly.
        exact: usize,
    },
    /// One demo's fit ended, screening or exact.
    Scored(Ranked),
}

/// The outcome of selection.
#[derive(Debug)]
pub struct Selection {
    /// Best first.
    pub ranking: Vec<Ranked>,
    /// The demos in the order of the ranking.
    pub demos: Vec<Demo>,
    /// The registration of the best demo to the test scene (`forward`: demo to scene).
    pub best: Registration,
    /// The clouds of the demos, in the order of the ranking, and of the scene.
    clouds: Vec<Cloud>,
    target: Cloud,
    /// The registration settings of each demo's step, in the order of the ranking.
    params: Vec<RpmParams>,
}

impl Selection {
    /// The registration whose forward map warps the `k`-th ranked demo's trajectory:
    /// the ranking's own for the best demo when `warp` asks for the ranking's
    /// annealing, else the demo registered to the scene again with `warp`'s.
    ///
    /// # Errors
    /// A registration error.
    pub fn warp(&self, k: usize, warp: &WarpConfig) -> Result<Registration> {
        let params = warp.params(&self.params[k]);
        if k == 0 && params == self.params[0] {
            return Ok(self.best.clone());
        }
        Ok(register(&self.clouds[k], &self.target, &params)?)
    }
}

/// A candidate demo and its file.
#[derive(Debug)]
pub struct CandidateDemo {
    /// The file it was read from.
    pub path: PathBuf,
    /// The demo.
    pub demo: Demo,
}

/// The demos of `task` (and `step`, when given) in `library`.
///
/// # Errors
/// A demo file of the library that fails to read (named), or no candidate.
pub fn candidates(library: &Library, task: &str, step: Option<&str>) -> Result<Vec<CandidateDemo>> {
    let (entries, unreadable) = library.entries();
    if let Some(bad) = unreadable.first() {
        // The error names the file.
        bail!("{} (run `lfd demos check`)", bad.error);
    }
    let chosen: Vec<_> =
        entries.iter().filter(|e| e.info.task == task && step.is_none_or(|s| e.info.step == s)).collect();
    if chosen.is_empty() {
        let what = step.map_or_else(|| format!("task `{task}`"), |s| format!("task `{task}` step {s}"));
        bail!(
            "the demo library {} has no demos of {what} ({} demos in all); record some or run `lfd demos synthesize`",
            library.root().display(),
            entries.len()
        );
    }
    chosen
        .par_iter()
        .map(|e| {
            let path = library.absolute(e);
            let demo = read_demo(&path)?;
            Ok(CandidateDemo { path, demo })
        })
        .collect()
}

/// The registration cloud of a demo's scene (with its labels when it has them).
///
/// # Errors
/// A cloud too small to register, or labels of the wrong size, naming `file`.
pub fn demo_cloud(demo: &Demo, file: &Path) -> Result<Cloud> {
    let cloud = &demo.scene.cloud;
    let points: Vec<[f64; 3]> = cloud.points.iter().map(|p| p.map(f64::from)).collect();
    let labels = cloud
        .probabilities
        .as_ref()
        .map(|(k, values)| ClassProbabilities::new(*k, values.iter().map(|&v| f64::from(v)).collect(), "demo"))
        .transpose();
    labels
        .and_then(|labels| Cloud::new(&points, labels, "demo"))
        .with_context(|| format!("{}: demo `{}`", file.display(), demo.info.id))
}

/// The registration cloud of the labelled test scene.
///
/// # Errors
/// A scene with too few points.
pub fn scene_cloud(scene: &Labelled) -> Result<Cloud> {
    let labels = ClassProbabilities::new(
        scene.classes.len(),
        scene.probabilities.iter().map(|&v| f64::from(v)).collect(),
        "scene",
    )?;
    Cloud::new(&scene.points, Some(labels), "scene").context("the test scene")
}

/// Ranks `demos` for the test `scene`, each demo registered with its own step's
/// settings (a scene whose step is not known is ranked against the demos of every step);
/// `no_prior` registers and scores without labels.
/// `progress` hears when ranking begins and of each fit as it ends (from several
/// threads).
///
/// # Errors
/// A demo of no rope step, a demo whose labels do not fit the scene's classes, a demo
/// without labels when the prior is on, or a registration error.
pub fn select(
    scene: &Labelled,
    demos: Vec<CandidateDemo>,
    config: &TransferConfig,
    no_prior: bool,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Selection> {
    let prior_on = !no_prior && config.similarity()?.is_some();
    let mut steps = Vec::with_capacity(demos.len());
    for c in &demos {
        let step = RopeStep::parse(&c.demo.info.step)
            .with_context(|| format!("{}: demo `{}`: field `step`", c.path.display(), c.demo.info.id))?;
        match &c.demo.scene.cloud.probabilities {
            Some((k, _)) if *k != scene.classes.len() => bail!(
                "{}: demo `{}` is labelled with {k} classes, the scene with {} ({}): they are of different tasks",
                c.path.display(),
                c.demo.info.id,
                scene.classes.len(),
                scene.classes.join("/")
            ),
            // Scored without an appearance term it would outrank every labelled demo.
            None if prior_on => bail!(
                "{}: demo `{}` has no class probabilities, which the appearance prior needs: \
                 rank without it (--no-prior), or remove the demo",
                c.path.display(),
                c.demo.info.id
            ),
            _ => {}
        }
        steps.push(step);
    }
    let clouds = demos.iter().map(|c| demo_cloud(&c.demo, &c.path)).collect::<Result<Vec<_>>>()?;
    // One ranking per step, each with that step's settings (paper eq. 7's beta, the
    // starting turns), merged by score: the exactly registered demos first, as in each.
    // Sorted by step (each step's in the library's order), a step's demos are one run.
    let mut by_step: Vec<(RopeStep, CandidateDemo, Cloud)> =
        steps.into_iter().zip(demos).zip(clouds).map(|((s, d), c)| (s, d, c)).collect();
    by_step.sort_by_key(|(step, ..)| step.number());
    let across_steps = by_step.first().map(|(s, ..)| *s) != by_step.last().map(|(s, ..)| *s);
    let mut groups: Vec<(RankParams, Range<usize>)> = Vec::new();
    let mut start = 0;
    for step in RopeStep::ALL {
        let end = start + by_step[start..].iter().take_while(|(s, ..)| *s == step).count();
        if end > start {
            groups.push((config.rank_params(step, no_prior, across_steps)?, start..end));
        }
        start = end;
    }
    let (demos, clouds): (Vec<CandidateDemo>, Vec<Cloud>) = by_step.into_iter().map(|(_, d, c)| (d, c)).unzip();
    let scene_cloud = scene_cloud(scene)?;
    let exact_of = |(p, run): &(RankParams, Range<usize>)| exact_count(run.len(), p);
    let exact = groups.iter().map(exact_of).sum();
    let screened = groups.iter().filter(|g| exact_of(g) < g.1.len()).map(|g| g.1.len()).sum();
    progress(Progress::Ranking { screened, exact });
    // The ranker's cost is the configured score over `bending_weight`
    // (`TransferConfig::rank_params`); without the prior it has no appearance terms.
    let bending_weight = config.selection.bending_weight;
    let ranked = |i: usize, e: &RankEntry| Ranked {
        id: demos[i].demo.info.id.clone(),
        step: demos[i].demo.info.step.clone(),
        score: bending_weight * e.cost,
        bending: e.bending_forward + e.bending_backward.unwrap_or(0.0),
        appearance: e.appearance,
        histogram: e.histogram,
        exact: e.exact,
    };
    let mut entries = Vec::with_capacity(demos.len());
    let mut bests = Vec::with_capacity(groups.len());
    for (g, (p, run)) in groups.iter().enumerate() {
        let target = Candidate::new(scene_cloud.clone(), p)?;
        let sources = &clouds[run.clone()];
        let ranking =
            rank_clouds_observed(&target, sources, p, &|e| progress(Progress::Scored(ranked(run.start + e.source, e))))
                .map_err(|e| match e {
                    // The index is among this step's demos: name the demo.
                    RegistrationError::InSource { index, error } => {
                        let c = &demos[run.start + index];
                        anyhow!("{}: demo `{}`: {error}", c.path.display(), c.demo.info.id)
                    }
                    other => other.into(),
                })
                .context("ranking the demos")?;
        entries.extend(ranking.entries.into_iter().map(|e| (g, e)));
        bests.push(ranking.best);
    }
    entries.sort_by(|(_, a), (_, b)| b.exact.cmp(&a.exact).then(a.cost.total_cmp(&b.cost)));
    let Some(&(first, _)) = entries.first() else { bail!("no demos to rank") };
    let best = bests.swap_remove(first);
    // Each entry's index among all the demos.
    let order: Vec<usize> = entries.iter().map(|(g, e)| groups[*g].1.start + e.source).collect();
    let ranking = entries.iter().zip(&order).map(|((_, e), &i)| ranked(i, e)).collect();
    let params = entries.iter().map(|(g, _)| groups[*g].0.exact.clone()).collect();
    let mut demos: Vec<Option<Demo>> = demos.into_iter().map(|c| Some(c.demo)).collect();
    let mut clouds: Vec<Option<Cloud>> = clouds.into_iter().map(Some).collect();
    let demos = order.iter().filter_map(|&i| demos[i].take()).collect();
    let clouds = order.iter().filter_map(|&i| clouds[i].take()).collect();
    Ok(Selection { ranking, demos, best, clouds, target: scene_cloud, params })
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::super::fixtures;

    /// A rope-like curve of 60 points lying on a table, bent by `bend`.
    fn curve_points(bend: f64) -> Vec<[f64; 3]> {
        (0..60)
            .map(|i| f64::from(i) / 59.0)
            .map(|t| [0.5 + 0.3 * t, -0.2 + 0.4 * t + bend * (std::f64::consts::PI * t).sin(), 0.7])
            .collect()
    }

    fn curve(bend: f64) -> Cloud {
        Cloud::new(&curve_points(bend), None, "curve").unwrap()
    }

    fn selection() -> Selection {
        let params = RpmParams { prior: None, ..RpmParams::default() };
        let (clouds, target) = (vec![curve(0.02), curve(-0.05)], curve(0.08));
        let best = register(&clouds[0], &target, &params).unwrap();
        Selection { ranking: Vec::new(), demos: Vec::new(), best, clouds, target, params: vec![params; 2] }
    }

    /// A demo of `step` whose scene cloud is the rope-like curve bent by `bend`.
    fn demo(id: &str, step: &str, bend: f64) -> CandidateDemo {
        let points = curve_points(bend).iter().map(|p| p.map(|x| x as f32)).collect();
        CandidateDemo { path: PathBuf::from(format!("{id}.mcap")), demo: fixtures::demo(id, step, points, Vec::new()) }
    }

    /// The test scene: the curve bent by `bend`, without labels.
    fn scene(bend: f64) -> Labelled {
        let points = curve_points(bend);
        let n = points.len();
        Labelled {
            points,
            rgb: vec![[0, 0, 0]; n],
            pixels: vec![[0, 0]; n],
            classes: vec!["rope".into()],
            probabilities: vec![1.0; n],
        }
    }

    #[test]
    fn a_scene_of_no_known_step_is_ranked_against_the_demos_of_every_step_each_with_its_step_s_settings() {
        let mut config = TransferConfig::default();
        config.selection.beta = [1.0, 2.0, 3.0];
        config.selection.turns = [1, 2, 4];
        config.selection.top_k = 1;
        // Step 2's demo is the scene's own shape; the others are bent away from it.
        let bends = [("a", "1", -0.06), ("b", "1", 0.0), ("c", "3", 0.03), ("d", "2", 0.08), ("e", "3", -0.03)];
        let demos = bends.iter().map(|&(id, step, bend)| demo(id, step, bend)).collect();
        let heard = std::sync::Mutex::new(Vec::new());
        let selection = select(&scene(0.08), demos, &config, true, &|p| heard.lock().unwrap().push(p)).unwrap();
        // Steps 1 and 3 screen their two demos and register the best exactly; step 2's
        // one demo is registered exactly without screening. The fits heard are those.
        let heard = heard.into_inner().unwrap();
        assert_eq!(heard.first(), Some(&Progress::Ranking { screened: 4, exact: 3 }), "{heard:?}");
        let fits = |exact: bool| heard.iter().filter(|p| matches!(p, Progress::Scored(r) if r.exact == exact)).count();
        assert_eq!((fits(false), fits(true)), (4, 3), "{heard:?}");
        let ids: Vec<&str> = selection.ranking.iter().map(|r| r.id.as_str()).collect();
        assert_eq!(ids.len(), 5, "{ids:?}");
        assert_eq!(ids[0], "d", "{:?}", selection.ranking);
        // Each step's best is registered exactly, and those come first, by score; then
        // those screened only, by score.
        let exact: Vec<bool> = selection.ranking.iter().map(|r| r.exact).collect();
        assert_eq!(exact, [true, true, true, false, false], "{:?}", selection.ranking);
        for part in [&selection.ranking[..3], &selection.ranking[3..]] {
            assert!(part.windows(2).all(|w| w[0].score <= w[1].score), "{:?}", selection.ranking);
        }
        for (k, (ranked, demo)) in selection.ranking.iter().zip(&selection.demos).enumerate() {
            assert_eq!(ranked.id, demo.info.id);
            let step = RopeStep::parse(&demo.info.step).unwrap();
            assert_eq!(selection.params[k], config.rank_params(step, true, true).unwrap().exact, "{}", ranked.id);
        }
        // Each exact cost is its demo's registration with its own step's settings, and
        // the best demo's registration is kept.
        for (k, ranked) in selection.ranking.iter().enumerate().filter(|(_, r)| r.exact) {
            let again = register(&selection.clouds[k], &selection.target, &selection.params[k]).unwrap();
            let bending = again.bending_forward + again.bending_backward.unwrap_or(0.0);
            assert!((bending - ranked.bending).abs() < 1e-12, "{}: {bending} against {}", ranked.id, ranked.bending);
            if k == 0 {
                assert_eq!(selection.best.bending_forward.to_bits(), again.bending_forward.to_bits());
            }
        }
        // A demo of no rope step is refused by name.
        let e = select(&scene(0.08), vec![demo("x", "4", 0.0)], &config, true, &|_| {}).unwrap_err();
        assert!(format!("{e:#}").contains("x.mcap: demo `x`: field `step`"), "{e:#}");
    }

    /// A demo of `step` as [`demo`], every point labelled with the two-class
    /// distribution `label`.
    fn labelled_demo(id: &str, step: &str, bend: f64, label: [f32; 2]) -> CandidateDemo {
        let mut c = demo(id, step, bend);
        let n = c.demo.scene.cloud.points.len();
        c.demo.scene.cloud.probabilities = Some((2, label.repeat(n)));
        c
    }

    #[test]
    fn the_label_histograms_weigh_by_their_across_steps_weight_when_the_demos_are_of_several_steps() {
        let mut config = TransferConfig::default();
        // The histograms alone carry the labels: no prior in the correspondences, no
        // mismatch term.
        config.selection.beta = [0.0; 3];
        config.selection.appearance_weight = 0.0;
        let scene =
            Labelled { classes: vec!["a".into(), "b".into()], probabilities: [1.0, 0.0].repeat(60), ..scene(0.08) };
        let (like, unlike) = ([1.0, 0.0], [0.0, 1.0]);
        let chosen = |config: &TransferConfig, demos| {
            select(&scene, demos, config, false, &|_| {}).unwrap().ranking[0].id.clone()
        };
        // Within a step the histograms weigh 0: the demo of the scene's shape wins though
        // its labels are all unlike the scene's.
        let one_step = || vec![labelled_demo("shape", "2", 0.08, unlike), labelled_demo("labels", "2", 0.0, like)];
        assert_eq!(chosen(&config, one_step()), "shape");
        // Demos of two steps: the histograms weigh 100 and the like-labelled demo wins.
        let two_steps = || vec![labelled_demo("shape", "1", 0.08, unlike), labelled_demo("labels", "2", 0.0, like)];
        assert_eq!(chosen(&config, two_steps()), "labels");
        // Weighed 0 across steps as well, the shape wins again.
        config.selection.histogram_weight_across_steps = 0.0;
        assert_eq!(chosen(&config, two_steps()), "shape");
    }

    #[test]
    fn the_warp_is_the_ranking_s_registration_unless_another_annealing_is_asked_for() {
        let selection = selection();
        let same = WarpConfig::default();
        let at = [0.65, 0.0, 0.7];
        let (reused, best) = (selection.warp(0, &same).unwrap().forward.eval(&at), selection.best.forward.eval(&at));
        assert!(reused.iter().zip(&best).all(|(a, b)| a.to_bits() == b.to_bits()), "{reused:?} against {best:?}");
        // The second-ranked demo is registered anew, as the best was.
        let second = selection.warp(1, &same).unwrap();
        let again = register(&selection.clouds[1], &selection.target, &selection.params[1]).unwrap();
        assert_eq!(second.bending_forward.to_bits(), again.bending_forward.to_bits());
        assert!((second.bending_forward - selection.best.bending_forward).abs() > 1e-6);
        // A stiffer annealing over more iterations fits another, smoother warp.
        let stiff = selection.warp(0, &WarpConfig { iterations: 50, bend_init: 10.0, bend_final: 0.1 }).unwrap();
        assert_eq!(stiff.iterations, 50);
        assert!(
            stiff.bending_forward < selection.best.bending_forward,
            "{} against {}",
            stiff.bending_forward,
            selection.best.bending_forward
        );
    }
}
