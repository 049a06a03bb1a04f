//! `agree_security`: the verbs of `ros2 security` the suite needs, writing the same keystore.

use agree_security::{check_enclave, generate_artifacts, Governance, Keystore, Period, Policy};
use anyhow::Context;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    version,
    about = "SROS2 keystores for the AGREE suite (the layout of `ros2 security`)",
    after_help = "The domain id of new governance and permissions documents is ROS_DOMAIN_ID (default 0)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// A new keystore: its CA, and the domain's governance signed by it.
    #[command(name = "create_keystore")]
    CreateKeystore { keystore: PathBuf },
    /// A key and certificate for an enclave, with wildcard permissions.
    #[command(name = "create_enclave")]
    CreateEnclave { keystore: PathBuf, name: String },
    /// An enclave's permissions from its entry in a policy file, signed.
    #[command(name = "create_permission")]
    CreatePermission {
        keystore: PathBuf,
        name: String,
        policy: PathBuf,
    },
    /// The keystore if missing, then every enclave of the policy with its permissions.
    #[command(name = "generate_artifacts")]
    GenerateArtifacts {
        #[arg(short = 'k', long)]
        keystore: PathBuf,
        #[arg(short = 'p', long = "policy-files", num_args = 1..)]
        policies: Vec<PathBuf>,
        /// Enclaves to create with wildcard permissions besides the policy's.
        #[arg(short = 'e', long = "enclaves", num_args = 1..)]
        enclaves: Vec<String>,
    },
    /// The keystore's enclaves.
    #[command(name = "list_enclaves")]
    ListEnclaves { keystore: PathBuf },
    /// What a node checks of its enclave before it starts secured.
    Check { keystore: PathBuf, name: String },
}

fn now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0)
}

fn domain_id() -> anyhow::Result<u16> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => s
            .trim()
            .parse()
            .with_context(|| format!("ROS_DOMAIN_ID=`{s}`: expected a whole number")),
        _ => Ok(0),
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::CreateKeystore { keystore } => {
            Keystore::create(&keystore, &Governance::sros2_default(domain_id()?), now())?;
            println!("created keystore {}", keystore.display());
        }
        Command::CreateEnclave { keystore, name } => {
            let dir =
                Keystore::open(&keystore)?.create_enclave(&name, Period::sros2_from(now()))?;
            println!("created enclave {name} in {}", dir.display());
        }
        Command::CreatePermission {
            keystore,
            name,
            policy,
        } => {
            let p = Policy::load(&policy)?;
            Keystore::open(&keystore)?.create_permission(p.enclave(&name, &policy)?)?;
            println!("signed permissions of {name} from {}", policy.display());
        }
        Command::GenerateArtifacts {
            keystore,
            policies,
            enclaves,
        } => {
            let gov = Governance::sros2_default(domain_id()?);
            let mut extra = enclaves;
            if policies.is_empty() {
                anyhow::ensure!(
                    !extra.is_empty(),
                    "give a policy file (-p) or enclaves (-e)"
                );
                let ks = match Keystore::open(&keystore) {
                    Ok(ks) => ks,
                    Err(_) => Keystore::create(&keystore, &gov, now())?,
                };
                for name in &extra {
                    ks.create_enclave(name, Period::sros2_from(now()))?;
                    println!("enclave {name}");
                }
            }
            for policy in &policies {
                let (_, made) = generate_artifacts(&keystore, policy, &extra, &gov, now())?;
                extra.clear();
                for name in made {
                    println!("enclave {name}");
                }
            }
        }
        Command::ListEnclaves { keystore } => {
            for name in Keystore::open(&keystore)?.enclaves()? {
                println!("{name}");
            }
        }
        Command::Check { keystore, name } => {
            // As a node finds it: a device host's keystore may hold its enclaves and no CA.
            let dir = keystore
                .join("enclaves")
                .join(agree_security::keystore::enclave_relative_dir(&name)?);
            let id = check_enclave(&dir, now())?;
            agree_security::check_domain(&dir, domain_id()?)?;
            println!(
                "{name}: CN={} valid until {} UTC, signed documents verify",
                id.subject,
                agree_security::pki::iso8601(id.period.not_after)
            );
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
