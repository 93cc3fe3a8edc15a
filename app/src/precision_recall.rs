//! Precision and recall of a ranking, as the paper evaluates demo selection (section
//! VI-A(iii), Fig. 4): at every cut-off k, the recall of the top k and the interpolated
//! precision, averaged over the rankings of many test scenes.

/// Interpolated precision and recall at the cut-offs k = 1..=n of one ranking, or their
/// means over several.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Curve {
    /// `precision[k - 1]`: the highest precision `|V(j) ∩ V_g| / j` at any cut-off
    /// j >= k (the interpolated precision of the reference the paper cites, under
    /// which precision falls as recall grows).
    pub precision: Vec<f64>,
    /// `recall[k - 1] = |V(k) ∩ V_g| / |V_g|`.
    pub recall: Vec<f64>,
    /// Average precision: the mean, over the relevant elements, of the precision of
    /// the top k down to each.
    pub average_precision: f64,
}

impl Curve {
    /// The curve of a ranking whose `relevant[i]` says whether its element i (best
    /// first) is in `V_g`; `None` when none is.
    #[must_use]
    pub fn of(relevant: &[bool]) -> Option<Self> {
        let total = relevant.iter().filter(|&&r| r).count();
        if total == 0 {
            return None;
        }
        let mut hits = 0;
        let mut at_k = Vec::with_capacity(relevant.len());
        let mut recall = Vec::with_capacity(relevant.len());
        let mut precision_sum = 0.0;
        for (k, &r) in relevant.iter().enumerate() {
            hits += usize::from(r);
            let precision = hits as f64 / (k + 1) as f64;
            if r {
                precision_sum += precision;
            }
            at_k.push(precision);
            recall.push(hits as f64 / total as f64);
        }
        let mut precision = at_k;
        for k in (0..precision.len().saturating_sub(1)).rev() {
            precision[k] = precision[k].max(precision[k + 1]);
        }
        Some(Self { precision, recall, average_precision: precision_sum / total as f64 })
    }

    /// The element-wise mean of `curves` (all of one length); `None` for none.
    #[must_use]
    pub fn mean(curves: &[Curve]) -> Option<Self> {
        let first = curves.first()?;
        let n = curves.len() as f64;
        let column = |pick: &dyn Fn(&Curve) -> &[f64], k: usize| curves.iter().map(|c| pick(c)[k]).sum::<f64>() / n;
        let len = first.recall.len();
        Some(Self {
            precision: (0..len).map(|k| column(&|c| &c.precision, k)).collect(),
            recall: (0..len).map(|k| column(&|c| &c.recall, k)).collect(),
            average_precision: curves.iter().map(|c| c.average_precision).sum::<f64>() / n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precision_is_interpolated_from_deeper_cut_offs_and_recall_counts_the_relevant() {
        // Relevant at ranks 2, 3 and 5 of 6.
        let c = Curve::of(&[false, true, true, false, true, false]).unwrap();
        assert_eq!(c.recall, [0.0, 1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0, 1.0, 1.0]);
        // Raw precision 0, 1/2, 2/3, 1/2, 3/5, 1/2; each the best at or below its rank.
        assert_eq!(c.precision, [2.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0, 0.6, 0.6, 0.5]);
        assert!((c.average_precision - (0.5 + 2.0 / 3.0 + 0.6) / 3.0).abs() < 1e-12);
        // A perfect ranking, and one with nothing to find.
        let perfect = Curve::of(&[true, true, false]).unwrap();
        assert_eq!((perfect.precision[1], perfect.recall[1], perfect.average_precision), (1.0, 1.0, 1.0));
        assert_eq!(Curve::of(&[false, false]), None);
    }

    #[test]
    fn curves_average_cut_off_by_cut_off() {
        let (a, b) = (Curve::of(&[true, false]).unwrap(), Curve::of(&[false, true]).unwrap());
        let m = Curve::mean(&[a, b]).unwrap();
        assert_eq!(m.recall, [0.5, 1.0]);
        assert_eq!(m.precision, [0.75, 0.5]);
        assert!((m.average_precision - 0.75).abs() < 1e-12);
        assert_eq!(Curve::mean(&[]), None);
    }
}
