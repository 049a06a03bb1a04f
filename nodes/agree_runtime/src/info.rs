//! What a node is before it touches DDS: its name, its embedded defaults, and its command line
//! resolved into typed parameters. The cores (and their tests, and the in-process course) use
//! this without the DDS stack; `NodeConfig` adds the participant's settings on top.

use crate::args::{ArgsError, RosArgs};
use crate::params::{NodeParams, Origin, ParamError, ParamSet, USE_SIM_TIME};

/// What a node binary tells the runtime about itself.
#[derive(Debug, Clone, Copy)]
pub struct NodeInfo {
    /// Default node name (`-r __node:=` overrides it).
    pub name: &'static str,
    /// The node's `config/` files as `(file name, text)`, embedded at build time; together they
    /// set every parameter (e.g. the node's own file and the shared `agree_model.yaml`).
    pub defaults: &'static [(&'static str, &'static str)],
}

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error(transparent)]
    Args(#[from] ArgsError),
    #[error(transparent)]
    Params(#[from] ParamError),
}

/// A command line resolved against a node's defaults: everything but DDS.
#[derive(Debug, Clone)]
pub struct ResolvedArgs<P: NodeParams> {
    pub args: RosArgs,
    pub name: String,
    pub namespace: String,
    pub params: P,
    /// What validating `params` built (the arm model).
    pub built: P::Built,
    pub use_sim_time: bool,
    /// The merged values behind `params`, by dotted name (what the parameter services serve).
    pub param_set: ParamSet,
}

impl NodeInfo {
    /// Resolve the command line (program name first): defaults, then `--params-file`s, then
    /// `-p name:=value`, validated.
    pub fn resolve<P: NodeParams>(
        &self,
        argv: impl IntoIterator<Item = impl Into<String>>,
    ) -> Result<ResolvedArgs<P>, ConfigError> {
        let args = RosArgs::parse(argv)?;
        let name = args
            .node_name
            .clone()
            .unwrap_or_else(|| self.name.to_string());
        let namespace = args.namespace.clone().unwrap_or_else(|| "/".to_string());
        let fqn = format!("{}/{}", namespace.trim_end_matches('/'), name);
        let mut set = ParamSet::new();
        for (file, yaml) in self.defaults {
            set.add_yaml(yaml, Origin::Defaults(file.to_string()), &fqn)?;
        }
        for file in &args.params_files {
            set.add_file(file, &fqn)?;
        }
        for (k, v) in &args.params {
            set.set_from_command_line(k, v)?;
        }
        let use_sim_time = set.take_bool(USE_SIM_TIME)?.unwrap_or(false);
        set.check_ranges(&self.docs())?;
        let params: P = set.resolve()?;
        let built = params.validate()?;
        Ok(ResolvedArgs {
            args,
            name,
            namespace,
            params,
            built,
            use_sim_time,
            param_set: set,
        })
    }

    /// `value`, this node's parameter group `prefix` (empty: all of them) held by a program
    /// rather than read as parameters (`origin` says what it is), inside the ranges the node's
    /// files declare: the ranges' one declaration, for values that skip start-up.
    pub fn check_ranges_of<T: serde::Serialize>(
        &self,
        prefix: &str,
        value: &T,
        origin: &str,
    ) -> Result<(), ParamError> {
        ParamSet::of(prefix, value, Origin::Given(origin.to_string())).check_ranges(&self.docs())
    }

    /// The numeric parameters (numbers and lists of numbers) of the node's default files that
    /// declare no `(range a..b)`: each node's tests hold this to what a range cannot describe
    /// (a seed, a table of inline maps).
    pub fn numbers_without_range(&self) -> Vec<String> {
        let docs = self.docs();
        let mut set = ParamSet::new();
        for (file, yaml) in self.defaults {
            // The defaults are the node's own embedded files, parsed by its tests already.
            let _ = set.add_yaml(
                yaml,
                Origin::Defaults(file.to_string()),
                &format!("/{}", self.name),
            );
        }
        set.numeric_names()
            .filter(|name| crate::param_server::range_of(&docs, name).is_none())
            .map(str::to_string)
            .collect()
    }

    /// What the node's default files say of each parameter: its description and range.
    pub fn docs(&self) -> std::collections::BTreeMap<String, crate::param_server::ParamDoc> {
        let mut docs = std::collections::BTreeMap::new();
        for (_, text) in self.defaults {
            docs.extend(crate::param_server::docs_from_yaml(text));
        }
        docs
    }

    /// The node's parameters without a command line: its defaults, then each YAML parameter
    /// file given as `(origin, text)` (its section for this node's name), validated. For running
    /// a node's core in another process, as the in-process course does.
    pub fn params_with<P: NodeParams>(&self, files: &[(&str, &str)]) -> Result<P, ParamError> {
        Ok(self.built_with(files)?.0)
    }

    /// [`NodeInfo::params_with`], and what validating them built (the arm model).
    pub fn built_with<P: NodeParams>(
        &self,
        files: &[(&str, &str)],
    ) -> Result<(P, P::Built), ParamError> {
        let fqn = format!("/{}", self.name);
        let mut set = ParamSet::new();
        for (file, yaml) in self.defaults {
            set.add_yaml(yaml, Origin::Defaults(file.to_string()), &fqn)?;
        }
        for (origin, yaml) in files {
            set.add_yaml(yaml, Origin::File(origin.to_string()), &fqn)?;
        }
        set.take_bool(USE_SIM_TIME)?;
        set.check_ranges(&self.docs())?;
        let params: P = set.resolve()?;
        let built = params.validate()?;
        Ok((params, built))
    }
}

/// The test each node crate holds on its config files, in its tests module:
/// `agree_runtime::every_number_declares_its_range!(NODE_INFO);`. Every number of the node's
/// config files declares its range there (`(range a..b)`), checked at start-up and on a set; left
/// out only what a range cannot describe.
#[macro_export]
macro_rules! every_number_declares_its_range {
    ($info:expr) => {
        #[test]
        fn every_number_declares_its_range() {
            assert_eq!($info.numbers_without_range(), Vec::<String>::new());
        }
    };
}
