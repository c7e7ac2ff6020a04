//! The energy terms: the one list of them. A node's energy E(x) = −T(x) log(P_prod P_g
//! P*_s) is a sum of terms, each `−T(x) log` of one factor (Eq. 2-9). Everything that
//! names the terms is derived from [`Term::ALL`] and its methods: the sums, the switches
//! of the ablation (`--disable-term`), the hierarchy file's energy fields and the
//! `energy` command's columns. How each term is computed is in `energy.rs`, dispatched
//! on [`Term`] there.
//!
//! The searches (the DP, exact search, the refinement, the confidence's changes) do not
//! name terms: they score a node by its [`Basis`], what its terms are computed from, and
//! carry one running sum per basis ([`ByBasis`]): the node's shape, its children's counts
//! per right-hand position, and the pairs of its children. A term of each basis enters
//! them through one function of the grammar: `log_shape`, `energy_by_basis_given_shape`
//! (counts) and `log_pairs_both` (pairs; the node's pair energy is −T(x) times the mean
//! over ordered child pairs of the summed pair terms). `docs/architecture.md` walks through
//! adding a term.

/// One energy term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Term {
    /// From `P_prod` (Eq. 2): derivation and cardinality.
    Production,
    /// From `P_g` (Eq. 3): the node's shape under its label.
    Geometry,
    /// From `P*_s` (Eq. 8): the layout of the node's children, pair by pair.
    Spatial,
}

/// What a term is computed from, which decides how the searches carry it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Basis {
    /// The node's label and the children's counts per right-hand position (none for a
    /// leaf node).
    Counts,
    /// The node's label and its shape descriptor.
    Shape,
    /// The node's label and each ordered pair of its children (right-hand positions and
    /// boxes), averaged over the pairs.
    Pairs,
}

impl Term {
    /// Every term, in the order they are summed and written.
    pub const ALL: [Term; 3] = [Term::Production, Term::Geometry, Term::Spatial];
    /// How many there are.
    pub const COUNT: usize = Term::ALL.len();

    /// The term's name in files, on the command line and in printed tables.
    pub const fn name(self) -> &'static str {
        match self {
            Term::Production => "production",
            Term::Geometry => "geometry",
            Term::Spatial => "spatial",
        }
    }

    /// What it is computed from.
    pub const fn basis(self) -> Basis {
        match self {
            Term::Production => Basis::Counts,
            Term::Geometry => Basis::Shape,
            Term::Spatial => Basis::Pairs,
        }
    }

    /// Whether `--disable-term` can switch it off (the ablation of Sec. 6.4). Production
    /// cannot: a hierarchy without derivation probabilities is no parse under a grammar.
    pub const fn switchable(self) -> bool {
        !matches!(self, Term::Production)
    }

    /// What it is, for the command line's help.
    pub const fn help(self) -> &'static str {
        match self {
            Term::Production => "The production term (Eq. 2)",
            Term::Geometry => "The geometry term (Eq. 3)",
            Term::Spatial => "The spatial term (Eq. 4, 8)",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// The energy of a node or a tree, term by term, each already `−T(x) log` of its factor.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Terms([f64; Term::COUNT]);

impl Terms {
    /// Terms from a value per term.
    pub fn from_fn(f: impl FnMut(Term) -> f64) -> Terms {
        Terms(Term::ALL.map(f))
    }

    /// Only `term`, at `value`.
    pub fn only(term: Term, value: f64) -> Terms {
        Terms::from_fn(|t| if t == term { value } else { 0.0 })
    }

    /// Their sum, the energy.
    pub fn total(&self) -> f64 {
        self.0.iter().sum()
    }

    /// The sum of the terms of one basis.
    pub fn of_basis(&self, basis: Basis) -> f64 {
        self.iter().filter(|(t, _)| t.basis() == basis).map(|(_, v)| v).sum()
    }

    /// Each term with its value, in [`Term::ALL`]'s order.
    pub fn iter(&self) -> impl Iterator<Item = (Term, f64)> + '_ {
        Term::ALL.iter().map(|&t| (t, self[t]))
    }
}

impl std::ops::Index<Term> for Terms {
    type Output = f64;
    fn index(&self, t: Term) -> &f64 {
        &self.0[t.index()]
    }
}

impl std::ops::IndexMut<Term> for Terms {
    fn index_mut(&mut self, t: Term) -> &mut f64 {
        &mut self.0[t.index()]
    }
}

impl std::ops::AddAssign for Terms {
    fn add_assign(&mut self, o: Terms) {
        for t in Term::ALL {
            self[t] += o[t];
        }
    }
}

/// A node's energy as the searches carry it: the sum of its terms of each [`Basis`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ByBasis {
    /// Terms of the children's counts.
    pub counts: f64,
    /// Terms of the node's shape.
    pub shape: f64,
    /// Terms of the children's pairs.
    pub pairs: f64,
}

impl ByBasis {
    /// `start` plus every basis: the node's energy on top of what `start` holds (its
    /// children's, say), summed in [`Term::ALL`]'s order.
    pub fn total_from(&self, start: f64) -> f64 {
        start + self.counts + self.shape + self.pairs
    }

    /// The energy without the shape terms, on top of `start`: what a partial state of the
    /// DP knows before its node, and so its shape, is chosen.
    pub fn without_shape_from(&self, start: f64) -> f64 {
        start + self.counts + self.pairs
    }

    /// Their sum.
    pub fn total(&self) -> f64 {
        self.counts + self.shape + self.pairs
    }
}

/// Which energy terms are switched on (for the ablation of Sec. 6.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TermMask {
    on: [bool; Term::COUNT],
    /// The cardinality factors of Eq. 2, inside the production term.
    pub cardinality: bool,
}

impl Default for TermMask {
    fn default() -> Self {
        TermMask { on: [true; Term::COUNT], cardinality: true }
    }
}

impl TermMask {
    /// Every term on but those in `off`.
    pub fn without(off: &[TermSwitch]) -> TermMask {
        let mut mask = TermMask::default();
        for switch in off {
            match *switch {
                TermSwitch::Term(t) => mask.on[t.index()] = false,
                TermSwitch::Cardinality => mask.cardinality = false,
            }
        }
        mask
    }

    /// Whether `term` is on.
    pub fn on(&self, term: Term) -> bool {
        self.on[term.index()]
    }
}

/// Something `--disable-term` switches off: a switchable [`Term`], or the cardinality
/// factors of the production term. Its values and help come from [`Term::ALL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TermSwitch {
    /// A whole term.
    Term(Term),
    /// The cardinality factors of Eq. 2.
    Cardinality,
}

impl TermSwitch {
    /// Every switch: the switchable terms, then cardinality.
    pub fn all() -> Vec<TermSwitch> {
        Term::ALL.into_iter().filter(|t| t.switchable()).map(TermSwitch::Term).chain([TermSwitch::Cardinality]).collect()
    }

    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            TermSwitch::Term(t) => t.name(),
            TermSwitch::Cardinality => "cardinality",
        }
    }

    /// What it switches off, for the command line's help.
    pub fn help(self) -> &'static str {
        match self {
            TermSwitch::Term(t) => t.help(),
            TermSwitch::Cardinality => "The cardinality factors of Eq. 2",
        }
    }
}

#[cfg(feature = "clap")]
impl clap::ValueEnum for TermSwitch {
    fn value_variants<'a>() -> &'a [Self] {
        static ALL: std::sync::OnceLock<Vec<TermSwitch>> = std::sync::OnceLock::new();
        ALL.get_or_init(TermSwitch::all)
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.name()).help(self.help()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terms_sum_in_the_order_of_the_list() {
        let value = |t: Term| [1.5, -0.25, 2.0, 0.125][t as usize % 4];
        let t = Terms::from_fn(value);
        let by_hand = Term::ALL.iter().fold(0.0, |sum, &term| sum + value(term));
        assert_eq!(t.total(), by_hand);
        assert_eq!(t.iter().map(|(term, _)| term).collect::<Vec<_>>(), Term::ALL);
        assert_eq!(t.of_basis(Basis::Shape), value(Term::Geometry));
        let mut sum = t;
        sum += Terms::only(Term::Spatial, 1.0);
        assert_eq!(sum[Term::Spatial], value(Term::Spatial) + 1.0);
        assert_eq!(sum[Term::Production], value(Term::Production));
        let mut names: Vec<&str> = Term::ALL.iter().map(|t| t.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Term::COUNT, "one name a term");
    }

    /// The hierarchy schema's energy object lists `total` and the terms of [`Term::ALL`],
    /// so a term added there and not to the schema fails here rather than in a user's
    /// validator.
    #[test]
    fn the_schema_names_every_term_and_no_other() {
        let schema: serde_json::Value = serde_json::from_str(include_str!("../../../../schemas/hierarchy.schema.json")).unwrap();
        let energy = &schema["$defs"]["energy"];
        let ours: Vec<&str> = ["total"].into_iter().chain(Term::ALL.iter().map(|t| t.name())).collect();
        let required: Vec<&str> = energy["required"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
        assert_eq!(required, ours);
        let mut properties: Vec<&str> = energy["properties"].as_object().unwrap().keys().map(String::as_str).collect();
        properties.sort_unstable();
        let mut sorted = ours.clone();
        sorted.sort_unstable();
        assert_eq!(properties, sorted);
    }

    #[test]
    fn switches_turn_off_what_they_name_and_nothing_else() {
        let m = TermMask::without(&[TermSwitch::Term(Term::Spatial), TermSwitch::Cardinality]);
        assert!(m.on(Term::Production) && m.on(Term::Geometry) && !m.on(Term::Spatial) && !m.cardinality);
        let all = TermSwitch::all();
        assert_eq!(all.last(), Some(&TermSwitch::Cardinality));
        for t in Term::ALL {
            assert_eq!(all.contains(&TermSwitch::Term(t)), t.switchable(), "{}", t.name());
            if t.switchable() {
                let mask = TermMask::without(&[TermSwitch::Term(t)]);
                assert!(Term::ALL.iter().all(|&u| mask.on(u) == (u != t)) && mask.cardinality, "{}", t.name());
            }
        }
    }
}
