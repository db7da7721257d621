//! The expressions of a topology file: dimension names, numbers, `pi`, + - *, `cos`, `sin`
//! and parentheses, parsed into the interpreter's [`Expr`].

use crate::linkage::Expr;
use std::collections::HashMap;

/// Radians in a degree, as `f64::to_radians` multiplies by it (so that an angle given in
/// degrees gives, bit for bit, what the coded leg's `to_radians` gives).
const DEG: f64 = std::f64::consts::PI / 180.0;

/// Parses an expression of dimension names, numbers, `pi`, + - *, `cos(..)`, `sin(..)` (of
/// radians) and parentheses.
pub(super) fn parse_expr(
    src: &str,
    dims: &HashMap<String, usize>,
    angles: &[bool],
) -> Result<Expr, String> {
    struct P<'a> {
        t: Vec<String>,
        i: usize,
        dims: &'a HashMap<String, usize>,
        angles: &'a [bool],
    }
    impl P<'_> {
        fn peek(&self) -> Option<&str> {
            self.t.get(self.i).map(String::as_str)
        }
        fn expr(&mut self) -> Result<Expr, String> {
            let mut e = self.term()?;
            while let Some(op) = self.peek().filter(|o| *o == "+" || *o == "-") {
                let add = op == "+";
                self.i += 1;
                let r = self.term()?;
                e = if add {
                    Expr::Add(Box::new(e), Box::new(r))
                } else {
                    Expr::Sub(Box::new(e), Box::new(r))
                };
            }
            Ok(e)
        }
        fn term(&mut self) -> Result<Expr, String> {
            let mut e = self.factor()?;
            while self.peek() == Some("*") {
                self.i += 1;
                e = Expr::Mul(Box::new(e), Box::new(self.factor()?));
            }
            Ok(e)
        }
        fn factor(&mut self) -> Result<Expr, String> {
            let tok = self.peek().ok_or("ends too early")?.to_string();
            self.i += 1;
            match tok.as_str() {
                "-" => Ok(Expr::Neg(Box::new(self.factor()?))),
                "(" => {
                    let e = self.expr()?;
                    if self.peek() != Some(")") {
                        return Err("a `(` is not closed".into());
                    }
                    self.i += 1;
                    Ok(e)
                }
                "pi" => Ok(Expr::Num(std::f64::consts::PI)),
                f @ ("cos" | "sin") => {
                    if self.peek() != Some("(") {
                        return Err(format!("`{f}` needs its argument in parentheses"));
                    }
                    let arg = Box::new(self.factor()?);
                    Ok(if f == "cos" {
                        Expr::Cos(arg)
                    } else {
                        Expr::Sin(arg)
                    })
                }
                t => match t.parse::<f64>() {
                    Ok(x) if x.is_finite() => Ok(Expr::Num(x)),
                    // an angle dimension is given in degrees and stands for radians here
                    _ => self
                        .dims
                        .get(t)
                        .map(|&i| {
                            if self.angles.get(i).copied().unwrap_or(false) {
                                Expr::Mul(Box::new(Expr::Dim(i)), Box::new(Expr::Num(DEG)))
                            } else {
                                Expr::Dim(i)
                            }
                        })
                        .ok_or_else(|| {
                            format!("`{t}` is not a dimension of this topology, a number or pi")
                        }),
                },
            }
        }
    }
    let mut t = Vec::new();
    let mut word = String::new();
    for c in src.chars() {
        if c.is_alphanumeric() || c == '_' || c == '.' {
            word.push(c);
            continue;
        }
        if !word.is_empty() {
            t.push(std::mem::take(&mut word));
        }
        match c {
            '+' | '-' | '*' | '(' | ')' => t.push(c.to_string()),
            c if c.is_whitespace() => {}
            c => return Err(format!("`{c}` is not allowed (sums and products only)")),
        }
    }
    if !word.is_empty() {
        t.push(word);
    }
    let mut p = P {
        t,
        i: 0,
        dims,
        angles,
    };
    let e = p.expr()?;
    if p.i != p.t.len() {
        return Err(format!("unexpected `{}`", p.t[p.i]));
    }
    Ok(e)
}
