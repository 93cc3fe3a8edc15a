//! Demo ranking: register one target against many sources in parallel and order them
//! by `bending(f) + bending(g)` (+ a weighted appearance mismatch), as demonstration
//! selection does (paper section VI).
//!
//! A cheap first pass ([`crate::screening`], fewer iterations, factorisations made once
//! per cloud) scores every source; the best `top_k` are then registered exactly and
//! ordered by their exact cost.

use rayon::prelude::*;

use crate::error::RegistrationError;
use crate::rpm::{Cloud, Registration, RegistrationCosts, RpmParams, register, register_screening};
use crate::screening::Screening;

/// Parameters of a ranking.
#[derive(Debug, Clone, PartialEq)]
pub struct RankParams {
    /// Parameters of the exact registration (20 iterations by default).
    pub exact: RpmParams,
    /// Annealing iterations of the screening pass (10, as rll/lfd's batch ranking).
    pub screening_iterations: usize,
    /// Sinkhorn iterations per annealing step of the screening pass, each step warm
    /// started from the previous one's scaling (5).
    pub screening_sinkhorn_iterations: usize,
    /// How many of the best-screened sources are registered exactly (5).
    pub top_k: usize,
}

impl Default for RankParams {
    fn default() -> Self {
        Self { exact: RpmParams::default(), screening_iterations: 10, screening_sinkhorn_iterations: 5, top_k: 5 }
    }
}

impl RankParams {
    /// The registration parameters of the screening pass.
    #[must_use]
    pub fn screening(&self) -> RpmParams {
        RpmParams {
            iterations: self.screening_iterations,
            sinkhorn_iterations: self.screening_sinkhorn_iterations,
            sinkhorn_warm_start: true,
            ..self.exact.clone()
        }
    }
}

/// A cloud with its screening factorisations, ready to be ranked against many times.
#[derive(Debug, Clone)]
pub struct Candidate {
    cloud: Cloud,
    screening: Screening,
}

impl Candidate {
    /// Precomputes what the screening pass needs of `cloud`.
    ///
    /// # Errors
    /// Invalid parameters, or a cloud whose fits are undetermined.
    pub fn new(cloud: Cloud, params: &RankParams) -> Result<Self, RegistrationError> {
        let screening = params.screening();
        screening.validate()?;
        let levels = Screening::new(cloud.basis(), &screening.bends(), screening.rot)?;
        Ok(Self { cloud, screening: levels })
    }

    /// The cloud.
    #[must_use]
    pub fn cloud(&self) -> &Cloud {
        &self.cloud
    }

    /// Its screening factorisations.
    #[must_use]
    pub fn screening(&self) -> &Screening {
        &self.screening
    }
}

/// One ranked source.
#[derive(Debug, Clone, PartialEq)]
pub struct RankEntry {
    /// Index of the source in the slice given to [`rank`].
    pub source: usize,
    /// `bending_forward + bending_backward + exact.appearance_weight * appearance +
    /// exact.histogram_weight * histogram`.
    pub cost: f64,
    /// Bending cost of `f` (registration frame).
    pub bending_forward: f64,
    /// Bending cost of `g`, bidirectional only.
    pub bending_backward: Option<f64>,
    /// Appearance mismatch, when both clouds carry labels and the prior is on.
    pub appearance: Option<f64>,
    /// Chi-squared distance of the clouds' label histograms, likewise.
    pub histogram: Option<f64>,
    /// Whether the costs come from the exact registration (else from screening).
    pub exact: bool,
}

impl RankEntry {
    fn new(source: usize, costs: &RegistrationCosts, params: &RpmParams, exact: bool) -> Self {
        Self {
            source,
            cost: costs.cost(params),
            bending_forward: costs.bending_forward,
            bending_backward: costs.bending_backward,
            appearance: costs.appearance,
            histogram: costs.histogram,
            exact,
        }
    }
}

/// The outcome of [`rank`].
#[derive(Debug, Clone)]
pub struct Ranking {
    /// Sources from best to worst: the exactly registered ones first.
    pub entries: Vec<RankEntry>,
    /// The exact registration of the best source.
    pub best: Registration,
}

/// Ranks `sources` for `target`.
///
/// # Errors
/// [`RegistrationError::InSource`] naming the source of lowest index that failed (the
/// same one whichever thread finishes first), or invalid parameters. An empty
/// `sources` gives [`RegistrationError::TooFewPoints`].
pub fn rank(target: &Candidate, sources: &[Candidate], params: &RankParams) -> Result<Ranking, RegistrationError> {
    let screening = params.screening();
    rank_with(
        target,
        sources.len(),
        |i| &sources[i].cloud,
        |i| register_screening(&sources[i].cloud, &sources[i].screening, &target.cloud, &target.screening, &screening),
        params,
        &|_| {},
    )
}

/// [`rank`] for sources that are ranked once: each source's screening factorisations
/// are made right before its screening fit and dropped after it, so they are still in
/// cache when used and their memory serves the next source.
///
/// # Errors
/// As [`rank`].
pub fn rank_clouds(target: &Candidate, sources: &[Cloud], params: &RankParams) -> Result<Ranking, RegistrationError> {
    rank_clouds_observed(target, sources, params, &|_| {})
}

/// [`rank_clouds`] that tells `observe` of every fit as it ends: each source's screening
/// entry, then the exact entries of the best `top_k`, in the order they finish (from
/// several threads at once).
///
/// # Errors
/// As [`rank`].
pub fn rank_clouds_observed(
    target: &Candidate,
    sources: &[Cloud],
    params: &RankParams,
    observe: &(dyn Fn(&RankEntry) + Sync),
) -> Result<Ranking, RegistrationError> {
    let screening = params.screening();
    let bends = screening.bends();
    rank_with(
        target,
        sources.len(),
        |i| &sources[i],
        |i| {
            let levels = Screening::new(sources[i].basis(), &bends, screening.rot)?;
            register_screening(&sources[i], &levels, &target.cloud, &target.screening, &screening)
        },
        params,
        observe,
    )
}

/// How many sources a ranking of `n` registers exactly: all of them when there are
/// no more than `top_k` (screening is skipped then), else the best `top_k` (at least one).
#[must_use]
pub fn exact_count(n: usize, params: &RankParams) -> usize {
    if params.top_k >= n { n } else { params.top_k.max(1) }
}

/// The two passes of a ranking over `n` sources: `screen(i)` scores source `i`, and the
/// best `top_k` of `cloud(i)` are registered exactly; `observe` hears of each entry.
fn rank_with<'a>(
    target: &Candidate,
    n: usize,
    cloud: impl Fn(usize) -> &'a Cloud + Sync,
    screen: impl Fn(usize) -> Result<RegistrationCosts, RegistrationError> + Sync,
    params: &RankParams,
    observe: &(dyn Fn(&RankEntry) + Sync),
) -> Result<Ranking, RegistrationError> {
    if n == 0 {
        return Err(RegistrationError::TooFewPoints { what: "source list", got: 0, needed: 1 });
    }
    // Screen every source unless every one is registered exactly anyway.
    let mut order: Vec<RankEntry> = Vec::new();
    let candidates: Vec<usize> = if exact_count(n, params) == n {
        (0..n).collect()
    } else {
        order = lowest_failure(
            (0..n)
                .into_par_iter()
                .map(|i| {
                    let result = screen(i).map(|costs| {
                        let entry = RankEntry::new(i, &costs, &params.exact, false);
                        observe(&entry);
                        entry
                    });
                    (i, result)
                })
                .collect(),
        )?;
        order.sort_by(|a, b| a.cost.total_cmp(&b.cost));
        order.drain(..exact_count(n, params)).map(|e| e.source).collect()
    };
    let mut exact = lowest_failure(
        candidates
            .par_iter()
            .map(|&i| {
                let result = register(cloud(i), &target.cloud, &params.exact).map(|reg| {
                    let entry = RankEntry::new(i, &reg.costs(), &params.exact, true);
                    observe(&entry);
                    (entry, reg)
                });
                (i, result)
            })
            .collect(),
    )?;
    exact.sort_by(|a, b| a.0.cost.total_cmp(&b.0.cost));
    let mut exact = exact.into_iter();
    let (first, best) =
        exact.next().ok_or(RegistrationError::TooFewPoints { what: "source list", got: 0, needed: 1 })?;
    let mut entries = vec![first];
    entries.extend(exact.map(|(e, _)| e));
    entries.append(&mut order);
    Ok(Ranking { entries, best })
}

/// The values of `results` (source index, its result), in order, or the error of the
/// failed source of lowest index as [`RegistrationError::InSource`]: the same error
/// whichever thread finished first.
fn lowest_failure<T>(results: Vec<(usize, Result<T, RegistrationError>)>) -> Result<Vec<T>, RegistrationError> {
    let mut values = Vec::with_capacity(results.len());
    let mut failure: Option<(usize, RegistrationError)> = None;
    for (index, result) in results {
        match result {
            Ok(value) => values.push(value),
            Err(error) if failure.as_ref().is_none_or(|(lowest, _)| index < *lowest) => failure = Some((index, error)),
            Err(_) => {}
        }
    }
    match failure {
        Some((index, error)) => Err(RegistrationError::InSource { index, error: Box::new(error) }),
        None => Ok(values),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ranking_reports_the_failed_source_of_lowest_index_not_the_first_to_fail() {
        let points: Vec<[f64; 3]> = (0..12)
            .map(|i| {
                let t = f64::from(i) * 0.37;
                [t.sin(), (1.3 * t).cos(), (0.7 * t).sin() * 0.3]
            })
            .collect();
        let params = RankParams::default();
        let target = Candidate::new(Cloud::new(&points, None, "target").unwrap(), &params).unwrap();
        let cloud = target.cloud().clone();
        // Sources 2 and 7 fail; 2 takes its time, so that 7 fails first on another thread.
        let screen = |i: usize| {
            if i == 2 {
                std::thread::sleep(std::time::Duration::from_millis(200));
            }
            if i == 2 || i == 7 {
                return Err(RegistrationError::InvalidParameter {
                    name: "test",
                    value: i as f64,
                    expected: "no failure",
                });
            }
            Ok(RegistrationCosts {
                bending_forward: i as f64,
                bending_backward: None,
                appearance: None,
                histogram: None,
            })
        };
        let pool = rayon::ThreadPoolBuilder::new().num_threads(4).build().unwrap();
        let err = pool.install(|| rank_with(&target, 10, |_| &cloud, screen, &params, &|_| {})).unwrap_err();
        assert!(matches!(err, RegistrationError::InSource { index: 2, .. }), "{err}");
        assert!(err.to_string().starts_with("source 2: parameter test = 2"), "{err}");
    }
}
